#include "auv/vehicle/description.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <sstream>

#include "auv/hal/protocol.hpp"
#include "auv/hal/text_file.hpp"
#include "auv/vehicle/description_toml.hpp"

namespace auv::vehicle {
namespace {

std::string fmt_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

/// Largest thrust a ThrusterSetpoints frame carries.
constexpr double kSetpointRangeN = hal::proto::tables::kSetpoints0[1].max;

// Bounds of the keys (docs/firmware.md, "Configuration bounds"), as the firmware's loader.
constexpr double kMaxMassKg = 1.0e6;     ///< masses, added masses, inertia (kg, kg m^2)
constexpr double kMaxDamping = 1.0e6;    ///< linear and quadratic damping coefficients
constexpr double kMaxForceN = 1.0e5;     ///< buoyancy
constexpr double kMaxLeverArmM = 100.0;  ///< thruster position from the CG

enum class Bound : std::uint8_t {
  kAny,       ///< finite
  kPositive,  ///< > 0
};

/// Whether the lower end of a number_in() interval is included.
enum class Lower : std::uint8_t { kClosed, kOpen };

/// Reads fields from one table, naming each by its full dotted path in error messages. The first
/// error wins; later calls are no-ops. The subset of firmware/src/config.cpp's reader that the
/// vehicle's two tables need, with the same messages.
class Reader {
 public:
  Reader(const toml::table* table, std::string path, std::string& error)
      : table_(table), path_(std::move(path)), error_(error) {}

  bool ok() const { return error_.empty(); }
  std::string field(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  void fail(const std::string& field_name, const std::string& what) {
    if (ok()) {
      error_ = "config: " + field_name + " " + what;
    }
  }

  /// Refuses any key not in `allowed`.
  void only(std::initializer_list<std::string_view> allowed) {
    if (!ok() || table_ == nullptr) {
      return;
    }
    for (const auto& [key, node] : *table_) {
      bool known = false;
      for (const std::string_view a : allowed) {
        known = known || key.str() == a;
      }
      if (!known) {
        fail(field(key.str()), "is not a known field");
        return;
      }
    }
  }

  const toml::node* node(std::string_view key) {
    if (!ok()) {
      return nullptr;
    }
    const toml::node* n = table_ == nullptr ? nullptr : table_->get(key);
    if (n == nullptr) {
      fail(field(key), "is missing");
    }
    return n;
  }

  Reader sub(std::string_view key) {
    const toml::node* n = node(key);
    const toml::table* t = n == nullptr ? nullptr : n->as_table();
    if (n != nullptr && t == nullptr) {
      fail(field(key), "must be a table");
    }
    return Reader(t, field(key), error_);
  }

  static bool check_bound(double v, Bound b) {
    return std::isfinite(v) && (b == Bound::kAny || v > 0.0);
  }
  static const char* bound_text(Bound b) {
    return b == Bound::kAny ? "must be a finite number" : "must be > 0";
  }

  static bool as_number(const toml::node& n, double& out) {
    if (const std::optional<double> f = n.value_exact<double>()) {
      out = *f;
      return true;
    }
    if (const std::optional<std::int64_t> i = n.value_exact<std::int64_t>()) {
      out = static_cast<double>(*i);
      return true;
    }
    return false;
  }

  void number(std::string_view key, double& out, Bound b = Bound::kAny) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    double v = 0.0;
    if (!as_number(*n, v)) {
      fail(field(key), "must be a number");
      return;
    }
    if (!check_bound(v, b)) {
      fail(field(key), std::string(bound_text(b)) + ", got " + fmt_number(v));
      return;
    }
    out = v;
  }

  /// A number in [lo, hi] (in (lo, hi] with Lower::kOpen).
  void number_in(std::string_view key, double& out, double lo, double hi,
                 Lower lower = Lower::kClosed) {
    double v = out;
    number(key, v, Bound::kAny);
    if (!ok()) {
      return;
    }
    if (!in_bounds(v, lo, hi, lower)) {
      fail(field(key), "must be in " + interval_text(lo, hi, lower) + ", got " + fmt_number(v));
      return;
    }
    out = v;
  }

  static bool in_bounds(double v, double lo, double hi, Lower lower) {
    return (lower == Lower::kOpen ? v > lo : v >= lo) && v <= hi;
  }
  static std::string interval_text(double lo, double hi, Lower lower) {
    return (lower == Lower::kOpen ? "(" : "[") + fmt_number(lo) + ", " + fmt_number(hi) + "]";
  }

  /// A fixed-length array of numbers, each in [lo, hi].
  template <std::size_t N>
  void numbers_in(std::string_view key, std::array<double, N>& out, double lo, double hi) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    const auto* arr = n->as_array();
    if (arr == nullptr || arr->size() != N) {
      fail(field(key), "must be an array of " + std::to_string(N) + " numbers");
      return;
    }
    std::array<double, N> a{};
    for (std::size_t i = 0; i < N; ++i) {
      const std::string item = field(key) + "[" + std::to_string(i) + "]";
      if (!as_number((*arr)[i], a[i])) {
        fail(item, "must be a number");
        return;
      }
      if (!check_bound(a[i], Bound::kAny)) {
        fail(item, std::string(bound_text(Bound::kAny)) + ", got " + fmt_number(a[i]));
        return;
      }
    }
    for (std::size_t i = 0; i < N; ++i) {
      if (!in_bounds(a[i], lo, hi, Lower::kClosed)) {
        fail(field(key) + "[" + std::to_string(i) + "]",
             "must be in " + interval_text(lo, hi, Lower::kClosed) + ", got " + fmt_number(a[i]));
        return;
      }
    }
    out = a;
  }

  void string(std::string_view key, std::string& out) {
    const toml::node* n = node(key);
    if (n == nullptr)
      return;
    const auto* s = n->as_string();
    if (s == nullptr) {
      fail(field(key), "must be a string");
      return;
    }
    out = s->get();
  }

  std::string& error() { return error_; }

 private:
  const toml::table* table_;
  std::string path_;
  std::string& error_;
};

// Moved from firmware/src/config.cpp (read_vehicle, read_thrusters), unchanged but for the
// signature: the root table in, the struct out.

void read_vehicle_table(Reader r, control::VehicleParams& p) {
  r.only({"m_u_kg", "m_v_kg", "m_w_kg", "i_r_kgm2", "k_u", "k_uu", "k_v", "k_vv", "k_w", "k_ww",
          "k_r", "k_rr", "buoyancy_w_n"});
  r.number_in("m_u_kg", p.m_u_kg, 0.0, kMaxMassKg, Lower::kOpen);
  r.number_in("m_v_kg", p.m_v_kg, 0.0, kMaxMassKg, Lower::kOpen);
  r.number_in("m_w_kg", p.m_w_kg, 0.0, kMaxMassKg, Lower::kOpen);
  r.number_in("i_r_kgm2", p.i_r_kgm2, 0.0, kMaxMassKg, Lower::kOpen);
  r.number_in("k_u", p.k_u, 0.0, kMaxDamping);
  r.number_in("k_uu", p.k_uu, 0.0, kMaxDamping);
  r.number_in("k_v", p.k_v, 0.0, kMaxDamping);
  r.number_in("k_vv", p.k_vv, 0.0, kMaxDamping);
  r.number_in("k_w", p.k_w, 0.0, kMaxDamping);
  r.number_in("k_ww", p.k_ww, 0.0, kMaxDamping);
  r.number_in("k_r", p.k_r, 0.0, kMaxDamping);
  r.number_in("k_rr", p.k_rr, 0.0, kMaxDamping);
  r.number_in("buoyancy_w_n", p.buoyancy_w_n, -kMaxForceN, kMaxForceN);
}

void read_thrusters_array(Reader& root, AllocationConfig& allocation, ThrusterNames& names) {
  const toml::node* n = root.node("thrusters");
  if (n == nullptr)
    return;
  const auto* arr = n->as_array();
  if (arr == nullptr || !arr->is_array_of_tables()) {
    root.fail("thrusters", "must be an array of tables ([[thrusters]])");
    return;
  }
  if (arr->empty() || arr->size() > kMaxThrusters) {
    root.fail("thrusters", "must list 1 to " + std::to_string(kMaxThrusters) + " thrusters, got " +
                               std::to_string(arr->size()));
    return;
  }
  allocation.count = arr->size();
  for (std::size_t i = 0; i < arr->size(); ++i) {
    Reader t((*arr)[i].as_table(), "thrusters[" + std::to_string(i) + "]", root.error());
    t.only({"name", "x_m", "y_m", "direction", "max_thrust_n"});
    ThrusterSpec& spec = allocation.thrusters[i];
    t.string("name", names[i]);
    t.number_in("x_m", spec.x_m, -kMaxLeverArmM, kMaxLeverArmM);
    t.number_in("y_m", spec.y_m, -kMaxLeverArmM, kMaxLeverArmM);
    t.numbers_in("direction", spec.direction, -1.0, 1.0);
    t.number("max_thrust_n", spec.max_thrust_n, Bound::kPositive);
    if (!t.ok())
      return;
    if (spec.max_thrust_n > kSetpointRangeN) {
      t.fail(t.field("max_thrust_n"), "must be <= " + fmt_number(kSetpointRangeN) +
                                          " (the setpoint frame's range), got " +
                                          fmt_number(spec.max_thrust_n));
      return;
    }
    const double norm =
        std::sqrt(spec.direction[0] * spec.direction[0] + spec.direction[1] * spec.direction[1] +
                  spec.direction[2] * spec.direction[2]);
    if (std::abs(norm - 1.0) > 1e-6) {
      t.fail(t.field("direction"), "must be a unit vector, got length " + fmt_number(norm));
      return;
    }
  }
  switch (validate(allocation)) {
    case AllocationError::kOk:
      break;
    case AllocationError::kRankDeficient:
      root.fail("thrusters",
                "cannot produce every generalized force F_u, F_v, F_w, T_r (allocation matrix "
                "has rank < 4)");
      break;
    case AllocationError::kBadCount:
    case AllocationError::kBadThruster:
      root.fail("thrusters", "geometry refused");
      break;
  }
}

}  // namespace

bool read_vehicle(const toml::table& root, control::VehicleParams& out, std::string& error) {
  std::string err;
  Reader r(&root, "", err);
  read_vehicle_table(r.sub("vehicle"), out);
  if (!err.empty()) {
    error = std::move(err);
    return false;
  }
  return true;
}

bool read_thrusters(const toml::table& root, AllocationConfig& out, ThrusterNames& names,
                    std::string& error) {
  std::string err;
  Reader r(&root, "", err);
  read_thrusters_array(r, out, names);
  if (!err.empty()) {
    error = std::move(err);
    return false;
  }
  return true;
}

bool parse_vehicle_description(std::string_view toml_text, VehicleDescription& out,
                               std::string& error) {
  error.clear();
  // toml++ 3.3.0 must never see invalid UTF-8 (auv/hal/text_file.hpp).
  if (const std::string bad = hal::utf8_error(toml_text); !bad.empty()) {
    error = "config: " + bad;
    return false;
  }
  toml::table root;
  try {
    root = toml::parse(toml_text);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    error = "config: TOML syntax error at line " + std::to_string(where.line) + ", column " +
            std::to_string(where.column) + ": " + std::string(e.description());
    return false;
  }
  VehicleDescription d;
  if (!read_vehicle(root, d.model, error) ||
      !read_thrusters(root, d.allocation, d.thruster_names, error)) {
    return false;
  }
  out = std::move(d);
  return true;
}

bool load_vehicle_description(const std::string& path, VehicleDescription& out,
                              std::string& error) {
  std::string text;
  if (!hal::read_text_file(path, text, error)) {
    error = "config: " + error;
    return false;
  }
  return parse_vehicle_description(text, out, error);
}

}  // namespace auv::vehicle
