#pragma once
/// \file
/// The parts of the module, each registering its functions and classes.

#include <pybind11/pybind11.h>

#include <string>
#include <vector>

namespace wallflow::python {

namespace py = pybind11;

void AddWorldAndRender(py::module_& m);  ///< load_world, World, Renderer, estimate_flow
void AddControl(py::module_& m);         ///< qcurve, WallFollower2D (control::WallController2D)
void AddSim(py::module_& m);             ///< sim

/// A Python sequence of numbers (or one number when allow_scalar) with
/// min_n..max_n entries, or a string as the command line takes it (units and
/// suffixes: loop::ParseList, angles from `angles_from` on). Throws
/// std::invalid_argument naming `what`.
std::vector<double> NumberList(const py::handle& value, const std::string& what, std::size_t min_n,
                               std::size_t max_n, std::size_t angles_from, bool allow_scalar = false);

}  // namespace wallflow::python
