// Python's public specs as the core's spec tree (common.hpp): the core reads them (specs.cpp).
#include "common.hpp"

#include <boost/json.hpp>
#include <nanobind/eigen/dense.h>

#include <cmath>

namespace elregion::py {

namespace {

constexpr int kMaxDepth = 32;

specs::json::value convert(nb::handle h, int depth) {
  namespace json = specs::json;
  require(depth <= kMaxDepth, "a spec nested more than 32 levels deep");
  if (h.is_none()) return nullptr;
  if (nb::isinstance<nb::bool_>(h)) return nb::cast<bool>(h);
  if (nb::isinstance<nb::int_>(h)) {
    try {
      return nb::cast<std::int64_t>(h);
    } catch (const nb::cast_error&) {
      throw InvalidArgument("a spec's integer does not fit 64 bits");
    }
  }
  if (nb::isinstance<nb::float_>(h)) return nb::cast<double>(h);
  if (nb::isinstance<nb::str>(h)) return json::string(nb::cast<std::string>(h));
  if (nb::isinstance<nb::dict>(h)) {
    json::object o;
    for (auto [key, value] : nb::borrow<nb::dict>(h)) {
      require(nb::isinstance<nb::str>(key), "a spec's keys are names");
      o[nb::cast<std::string>(key)] = convert(value, depth + 1);
    }
    return o;
  }
  if (nb::isinstance<nb::list>(h) || nb::isinstance<nb::tuple>(h)) {
    json::array a;
    for (nb::handle v : h) a.push_back(convert(v, depth + 1));
    return a;
  }
  if (nb::hasattr(h, "tolist"))  // a numpy array or scalar: its Python values
    return convert(h.attr("tolist")(), depth);
  throw InvalidArgument("a spec holds a " + nb::cast<std::string>(nb::type_name(h.type())) +
                        " (numbers, names, lists and mappings only)");
}

}  // namespace

specs::json::value to_spec(nb::handle h) { return convert(h, 0); }

nb::dict log_dict(LoopLog&& log) {
  nb::dict d;
  d["q"] = std::move(log.q);
  d["dq"] = std::move(log.dq);
  d["x"] = std::move(log.x);
  d["p"] = std::move(log.p);
  d["tau"] = std::move(log.tau);
  d["tau_cmd"] = std::move(log.tau_cmd);
  d["gravity"] = std::move(log.gravity);
  d["excess"] = std::move(log.excess);
  d["channels"] = std::move(log.channels);
  d["s"] = std::move(log.s);
  d["rot"] = std::move(log.rot);
  d["diverged"] = log.diverged;
  d["diverged_at"] = log.diverged_at;
  d["last"] = log.last;
  return d;
}

nb::list channel_list(const std::vector<ChannelSpec>& channels) {
  nb::list out;
  for (const auto& ch : channels) {
    nb::list shape;
    for (int d : ch.shape) shape.append(d);
    out.append(nb::make_tuple(ch.name, nb::tuple(shape)));
  }
  return out;
}

ReferenceSample reference_tuple(const nb::tuple& r, Eigen::Index n, Eigen::Index m) {
  require(nb::len(r) == 8, "a reference: (q_d, dq_d, ddq_d, p_d, R_d, x_d, dx_d, ddx_d)");
  ReferenceSample s;
  s.q_d = nb::cast<Vec>(r[0]);
  s.dq_d = nb::cast<Vec>(r[1]);
  s.ddq_d = nb::cast<Vec>(r[2]);
  s.p_d = nb::cast<Vec3>(r[3]);
  s.R_d = nb::cast<Mat3>(r[4]);
  s.x_d = nb::cast<Vec>(r[5]);
  s.dx_d = nb::cast<Vec>(r[6]);
  s.ddx_d = nb::cast<Vec>(r[7]);
  require(s.q_d.size() == n && s.dq_d.size() == n && s.ddq_d.size() == n &&
              s.x_d.size() == m && s.dx_d.size() == m && s.ddx_d.size() == m,
          "the reference needs n joint and m task values");
  return s;
}

}  // namespace elregion::py
