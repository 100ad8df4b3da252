#include "scene/units.hpp"

#include <cmath>
#include <cstdlib>
#include <utility>
#include <vector>

namespace gd {

namespace {

struct Unit {
  const char* name;
  Quantity quantity;
  int exponent;  // SI per unit: 10^exponent
};

const std::vector<Unit>& units() {
  static const std::vector<Unit> table = {
      {"m", Quantity::Length, 0},
      {"cm", Quantity::Length, -2},
      {"mm", Quantity::Length, -3},
      {"um", Quantity::Length, -6},
      {"\xC2\xB5m", Quantity::Length, -6},
      {"nm", Quantity::Length, -9},
      {"s", Quantity::Time, 0},
      {"ms", Quantity::Time, -3},
      {"us", Quantity::Time, -6},
      {"\xC2\xB5s", Quantity::Time, -6},
      {"ns", Quantity::Time, -9},
      {"N", Quantity::Force, 0},
      {"mN", Quantity::Force, -3},
      {"uN", Quantity::Force, -6},
      {"\xC2\xB5N", Quantity::Force, -6},
      {"nN", Quantity::Force, -9},
      {"pN", Quantity::Force, -12},
      {"N/m", Quantity::Stiffness, 0},
      {"kN/m", Quantity::Stiffness, 3},
      {"kg/m^3", Quantity::Density, 0},
      {"g/cm^3", Quantity::Density, 3},
      {"m/s", Quantity::Velocity, 0},
      {"cm/s", Quantity::Velocity, -2},
      {"mm/s", Quantity::Velocity, -3},
      {"m/s^2", Quantity::Acceleration, 0},
      {"rad/s", Quantity::AngularVelocity, 0},
  };
  return table;
}

// number (whose text is `digits`) times 10^exponent, as the decimal text "<digits>e<exponent>" reads: so
// "100 nN" is 100e-9 to the bit, where 100 * 1e-9 would round twice.
double scaled(const std::string& digits, double number, int exponent) {
  if (exponent == 0 || !std::isfinite(number) || digits.find_first_of("xX") != std::string::npos)
    return exponent == 0 ? number : number * std::pow(10.0, exponent);
  std::string mantissa = digits;
  long power = exponent;
  if (const auto e = digits.find_first_of("eE"); e != std::string::npos) {
    mantissa = digits.substr(0, e);
    power += std::strtol(digits.c_str() + e + 1, nullptr, 10);
  }
  return std::strtod((mantissa + "e" + std::to_string(power)).c_str(), nullptr);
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
  while (!unit.empty() && unit.front() == ' ')
    unit.erase(unit.begin());
  while (!unit.empty() && unit.back() == ' ')
    unit.pop_back();
  if (unit.empty()) {
    value = number;
    return true;
  }
  for (const Unit& u : units()) {
    if (unit != u.name) continue;
    if (u.quantity != q) {
      error = "unit '" + unit + "' does not measure what this key needs (" +
              (q == Quantity::Dimensionless ? std::string("a pure number")
                                            : std::string("SI unit ") + siUnit(q)) +
              ")";
      return false;
    }
    value = scaled(text.substr(0, std::size_t(end - begin)), number, u.exponent);
    return true;
  }
  error = "unknown unit '" + unit + "'";
  return false;
}

}  // namespace gd
