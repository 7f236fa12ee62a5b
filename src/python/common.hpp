// Shared by the binding translation units: Python's public specs (dicts of plain values) as the
// core's spec tree, and the trampolines' marker exception.
#pragma once

#include "elregion/afrbc.hpp"
#include "elregion/baselines.hpp"
#include "elregion/loop.hpp"
#include "specs.hpp"

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <string>

namespace elregion::py {

namespace nb = nanobind;

// A Python exception raised inside a trampoline while the loop ran: the error is restored in
// Python's error indicator, and this marker unwinds the C++ loop to the binding, which raises it.
struct PythonRaised {};

// A Python spec (dicts, lists, tuples, numbers, names, None, numpy arrays and scalars) as the
// core's spec tree, which the core reads (src/core/specs.hpp).
specs::json::value to_spec(nb::handle h);

// A closed loop's logs as a dict of arrays (what elregion.simulation.loop reads).
nb::dict log_dict(LoopLog&& log);

// A reference sample from Python's 8-tuple (q_d, dq_d, ddq_d, p_d, R_d, x_d, dx_d, ddx_d), checked
// for n joint and m task values.
ReferenceSample reference_tuple(const nb::tuple& r, Eigen::Index n, Eigen::Index m);

// A Python list of (name, shape) for channels.
nb::list channel_list(const std::vector<ChannelSpec>& channels);

void bind_law(nb::module_& m);
void bind_controllers(nb::module_& m);
void bind_paths(nb::module_& m);

}  // namespace elregion::py
