// The project's own include style works from the installed include/wallflow.
#include "control/single_wall.h"

#include <cmath>
#include <cstdio>

int main() {
  // The flow at bearing pi/2 of a wall on the left at theta = 0 is -mu (straight abeam).
  const double f = wallflow::control::SingleWallFlow(M_PI / 2, 0.0, 0.5);
  std::printf("single-wall flow abeam: %.17g\n", f);
  return std::abs(std::abs(f) - 0.5) < 1e-12 ? 0 : 1;
}
