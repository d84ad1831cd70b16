#pragma once
/// \file
/// Numbers in the control library's error messages: all 17 significant digits
/// a double holds, so that a message names exactly the value the caller passed.

#include <sstream>
#include <string>

namespace wallflow::control {

inline std::string ExactNumber(double x) {
  std::ostringstream os;
  os.precision(17);
  os << x;
  return os.str();
}

}  // namespace wallflow::control
