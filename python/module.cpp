// The Python module `wallflow`: errors of the libraries (bad input) raise
// ValueError with the command line's message; long calls release the GIL.
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <wallflow/wallflow.h>

#include "python/bindings.h"

PYBIND11_MODULE(wallflow, m) {
  namespace py = pybind11;
  m.doc() =
      "wallflow: wall following by wide-field integration of optic flow. Render worlds\n"
      "(load_world, Renderer), estimate optic flow (estimate_flow), steer on a circle flow\n"
      "(WallFollower2D: the wall controller, qcurve) and fly the closed loop (sim), as the `wallflow` command\n"
      "line does. SI units and radians; images are numpy arrays (H, W[, C]).";
  m.attr("__version__") = std::string(wallflow::version());
  // Bad input throws std::invalid_argument or std::runtime_error with a one-line
  // message naming the culprit, as the command line prints it.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::error_already_set&) {
      throw;
    } catch (const py::builtin_exception&) {
      throw;
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::runtime_error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  wallflow::python::AddWorldAndRender(m);
  wallflow::python::AddControl(m);
  wallflow::python::AddSim(m);
}
