// Parameter files (TOML, toml++) and range validation. Not real-time: allocates and reads files.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include <toml++/toml.h>

#include "exc/sim/arm_parameters.hpp"

namespace exc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Field {
  std::string_view section;  // "" = top level
  std::string_view key;
  int index;  // -1: scalar; 0..2: element of a 3-array
  double& (*ref)(ArmParameters&);
  double low;
  double high;
  bool low_open;  // low excluded
  std::string_view unit;
};

#define EXC_LINK_FIELDS(link)                                                                   \
  Field{#link, "mass_kg", -1,   [](ArmParameters& p) -> double& { return p.link.mass_kg; },                            \
        0.0,   1.0e5,     true, "kg"},                                                          \
      Field{#link, "inertia_kg_m2",                                                             \
            -1,    [](ArmParameters& p) -> double& { return p.link.inertia_kg_m2; },                                         \
            0.0,   1.0e6,                                                                       \
            true,  "kg m^2"},                                                                   \
      Field{#link, "length_m", -1,   [](ArmParameters& p) -> double& { return p.link.length_m; },                       \
            0.0,   20.0,       true, "m"},                                                      \
      Field{#link, "com_distance_m",                                                            \
            -1,    [](ArmParameters& p) -> double& { return p.link.com_distance_m; },                                         \
            0.0,   20.0,                                                                        \
            false, "m"},                                                                        \
      Field{#link, "com_angle_rad",                                                             \
            -1,    [](ArmParameters& p) -> double& { return p.link.com_angle_rad; },                                         \
            -kPi,  kPi,                                                                         \
            false, "rad"},                                                                      \
      Field{#link, "friction_Nm_s_rad",                                                         \
            -1,    [](ArmParameters& p) -> double& { return p.link.friction_Nm_s_rad; },                                         \
            0.0,   1.0e7,                                                                       \
            false, "N m s/rad"},                                                                \
      Field{#link, "min_position_rad",                                                          \
            -1,    [](ArmParameters& p) -> double& { return p.link.min_position_rad; },                                         \
            -kPi,  kPi,                                                                         \
            false, "rad"},                                                                      \
      Field {                                                                                   \
#link, "max_position_rad", -1,                                                              \
        [](ArmParameters & p) -> double& { return p.link.max_position_rad; }, -kPi, kPi, false, \
                                                                           "rad"                \
  }

#define EXC_VEC_FIELD(member, i, high, unit)                                                       \
  Field {                                                                                          \
    "end_stop", #member, i, [](ArmParameters& p) -> double& { return p.end_stop.member[i]; }, 0.0, \
        high, false, unit                                                                          \
  }

const std::array kFields{
    Field{"", "gravity_m_s2", -1, [](ArmParameters& p) -> double& { return p.gravity_m_s2; }, 0.0,
          20.0, false, "m/s^2"},
    EXC_LINK_FIELDS(boom),
    EXC_LINK_FIELDS(stick),
    EXC_LINK_FIELDS(bucket),
    Field{"payload", "mass_kg", -1, [](ArmParameters& p) -> double& { return p.payload.mass_kg; },
          0.0, 1.0e4, false, "kg"},
    Field{"payload", "distance_m", -1,
          [](ArmParameters& p) -> double& { return p.payload.distance_m; }, 0.0, 5.0, false, "m"},
    Field{"payload", "angle_rad", -1,
          [](ArmParameters& p) -> double& { return p.payload.angle_rad; }, -kPi, kPi, false, "rad"},
    EXC_VEC_FIELD(stiffness_Nm_rad, 0, 1.0e10, "N m/rad"),
    EXC_VEC_FIELD(stiffness_Nm_rad, 1, 1.0e10, "N m/rad"),
    EXC_VEC_FIELD(stiffness_Nm_rad, 2, 1.0e10, "N m/rad"),
    EXC_VEC_FIELD(damping_Nm_s_rad, 0, 1.0e9, "N m s/rad"),
    EXC_VEC_FIELD(damping_Nm_s_rad, 1, 1.0e9, "N m s/rad"),
    EXC_VEC_FIELD(damping_Nm_s_rad, 2, 1.0e9, "N m s/rad"),
    Field{"end_stop", "damping_ramp_rad", -1,
          [](ArmParameters& p) -> double& { return p.end_stop.damping_ramp_rad; }, 0.0, 0.1, true,
          "rad"},
};

#undef EXC_LINK_FIELDS
#undef EXC_VEC_FIELD

std::string field_name(const Field& f) {
  std::string name;
  if (!f.section.empty()) {
    name.append(f.section).append(".");
  }
  name.append(f.key);
  if (f.index >= 0) {
    name.append("[").append(std::to_string(f.index)).append("]");
  }
  return name;
}

std::string number(double value) {
  std::array<char, 32> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "%.6g", value);
  return buffer.data();
}

std::string range_text(const Field& f) {
  return std::string(f.low_open ? "(" : "[") + number(f.low) + ", " + number(f.high) + "] " +
         std::string(f.unit);
}

bool in_range(const Field& f, double value) {
  if (!std::isfinite(value) || value > f.high) {
    return false;
  }
  return f.low_open ? value > f.low : value >= f.low;
}

}  // namespace

std::string validate(const ArmParameters& parameters) {
  ArmParameters copy = parameters;
  for (const Field& f : kFields) {
    const double value = f.ref(copy);
    if (!in_range(f, value)) {
      return "field '" + field_name(f) + "' = " + number(value) + " is out of range; allowed " +
             range_text(f);
    }
  }
  const std::array<std::string_view, 3> links{"boom", "stick", "bucket"};
  for (std::size_t i = 0; i < 3; ++i) {
    const LinkParameters& link = parameters.link(i);
    if (!(link.min_position_rad < link.max_position_rad)) {
      return "field '" + std::string(links[i]) +
             ".min_position_rad' = " + number(link.min_position_rad) + " must be below " +
             std::string(links[i]) + ".max_position_rad = " + number(link.max_position_rad);
    }
  }
  return {};
}

ArmParametersResult parse_arm_parameters(std::string_view toml_text, std::string_view source_name) {
  ArmParametersResult result;
  const std::string source(source_name);
  toml::table table;
  try {
    table = toml::parse(toml_text, source);
  } catch (const toml::parse_error& error) {
    result.error = source + ": TOML syntax error: " + std::string(error.description());
    return result;
  }

  ArmParameters parameters;
  for (const Field& f : kFields) {
    const toml::node* node = nullptr;
    if (f.section.empty()) {
      node = table.get(f.key);
    } else if (const toml::table* section = table[f.section].as_table()) {
      node = section->get(f.key);
    }
    if (node != nullptr && f.index >= 0) {
      const toml::array* array = node->as_array();
      node = (array != nullptr && array->size() == 3)
                 ? array->get(static_cast<std::size_t>(f.index))
                 : nullptr;
      if (array == nullptr || array->size() != 3) {
        result.error = source + ": field '" + std::string(f.section) + "." + std::string(f.key) +
                       "' must be an array of 3 numbers (boom, stick, bucket), each in " +
                       range_text(f);
        return result;
      }
    }
    const std::optional<double> value =
        node != nullptr ? node->value<double>() : std::optional<double>{};
    if (!value) {
      result.error = source + ": field '" + field_name(f) +
                     (node == nullptr ? "' is missing" : "' is not a number") + "; allowed " +
                     range_text(f);
      return result;
    }
    f.ref(parameters) = *value;
  }

  // Unknown keys are errors: a typo must not silently fall back to a default.
  for (const auto& [key, node] : table) {
    const std::string_view k = key.str();
    bool known = false;
    for (const Field& f : kFields) {
      known = known || (f.section.empty() ? f.key == k : f.section == k);
    }
    if (!known) {
      result.error = source + ": unknown field '" + std::string(k) + "'";
      return result;
    }
    if (const toml::table* section = node.as_table()) {
      for (const auto& [inner, unused] : *section) {
        static_cast<void>(unused);
        bool inner_known = false;
        for (const Field& f : kFields) {
          inner_known = inner_known || (f.section == k && f.key == inner.str());
        }
        if (!inner_known) {
          result.error =
              source + ": unknown field '" + std::string(k) + "." + std::string(inner.str()) + "'";
          return result;
        }
      }
    }
  }

  std::string problem = validate(parameters);
  if (!problem.empty()) {
    result.error = source + ": " + problem;
    return result;
  }
  result.parameters = parameters;
  return result;
}

ArmParametersResult load_arm_parameters(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    return ArmParametersResult{std::nullopt, path + ": cannot open the parameter file"};
  }
  std::string text;
  std::array<char, 4096> buffer{};
  std::size_t count = 0;
  while ((count = std::fread(buffer.data(), 1, buffer.size(), file)) > 0) {
    text.append(buffer.data(), count);
    if (text.size() > 1U << 20U) {
      std::fclose(file);
      return ArmParametersResult{std::nullopt, path + ": parameter file larger than 1 MiB"};
    }
  }
  std::fclose(file);
  return parse_arm_parameters(text, path);
}

}  // namespace exc::sim
