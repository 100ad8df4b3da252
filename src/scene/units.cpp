#include "scene/units.hpp"

#include <cstdlib>
#include <utility>
#include <vector>

namespace gd {

namespace {

struct Unit {
  const char* name;
  Quantity quantity;
  double factor;  // SI per unit
};

const std::vector<Unit>& units() {
  static const std::vector<Unit> table = {
      {"m", Quantity::Length, 1.0},          {"cm", Quantity::Length, 1e-2},       {"mm", Quantity::Length, 1e-3},
      {"um", Quantity::Length, 1e-6},        {"\xC2\xB5m", Quantity::Length, 1e-6}, {"nm", Quantity::Length, 1e-9},
      {"s", Quantity::Time, 1.0},            {"ms", Quantity::Time, 1e-3},         {"us", Quantity::Time, 1e-6},
      {"\xC2\xB5s", Quantity::Time, 1e-6},   {"ns", Quantity::Time, 1e-9},         {"N", Quantity::Force, 1.0},
      {"mN", Quantity::Force, 1e-3},         {"uN", Quantity::Force, 1e-6},        {"\xC2\xB5N", Quantity::Force, 1e-6},
      {"nN", Quantity::Force, 1e-9},         {"pN", Quantity::Force, 1e-12},       {"N/m", Quantity::Stiffness, 1.0},
      {"kN/m", Quantity::Stiffness, 1e3},    {"kg/m^3", Quantity::Density, 1.0},   {"g/cm^3", Quantity::Density, 1e3},
      {"m/s", Quantity::Velocity, 1.0},      {"cm/s", Quantity::Velocity, 1e-2},   {"mm/s", Quantity::Velocity, 1e-3},
      {"m/s^2", Quantity::Acceleration, 1.0}, {"rad/s", Quantity::AngularVelocity, 1.0},
  };
  return table;
}

}  // namespace

const char* siUnit(Quantity q) {
  switch (q) {
    case Quantity::Dimensionless:
      return "";
    case Quantity::Length:
      return "m";
    case Quantity::Time:
      return "s";
    case Quantity::Force:
      return "N";
    case Quantity::Stiffness:
      return "N/m";
    case Quantity::Density:
      return "kg/m^3";
    case Quantity::Velocity:
      return "m/s";
    case Quantity::Acceleration:
      return "m/s^2";
    case Quantity::AngularVelocity:
      return "rad/s";
  }
  return "";
}

bool parseQuantity(const std::string& text, Quantity q, double& value, std::string& error) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double number = std::strtod(begin, &end);
  if (end == begin) {
    error = "'" + text + "' is not a number (with an optional unit)";
    return false;
  }
  std::string unit(end);
  while (!unit.empty() && unit.front() == ' ') unit.erase(unit.begin());
  while (!unit.empty() && unit.back() == ' ') unit.pop_back();
  if (unit.empty()) {
    value = number;
    return true;
  }
  for (const Unit& u : units()) {
    if (unit != u.name) continue;
    if (u.quantity != q) {
      error = "unit '" + unit + "' does not measure what this key needs (" +
              (q == Quantity::Dimensionless ? std::string("a pure number") : std::string("SI unit ") + siUnit(q)) + ")";
      return false;
    }
    value = number * u.factor;
    return true;
  }
  error = "unknown unit '" + unit + "'";
  return false;
}

}  // namespace gd
