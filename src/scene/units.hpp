// Values with units in scene files: "100 nN", "200 um", "0.2 us". Numbers without units are SI.
#pragma once

#include <string>

namespace gd {

enum class Quantity { Dimensionless, Length, Time, Force, Stiffness, Density, Velocity, Acceleration, AngularVelocity };

const char* siUnit(Quantity q);

// Parses "<number> <unit>" (or a bare number, taken as SI) into SI. Returns false with `error` set when
// the text is not a number, the unit is unknown, or it measures another quantity.
bool parseQuantity(const std::string& text, Quantity q, double& value, std::string& error);

}  // namespace gd
