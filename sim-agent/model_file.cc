#include "sim-agent/model_file.h"
#include "gait/json_text.h"

#include <array>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace gaitopt::sim {
namespace {

#define GAITOPT_MODEL_FIELD(name) ModelField{#name, &ModelParams::name}
constexpr std::array kFields = {
    GAITOPT_MODEL_FIELD(leg_stiffness_n_per_m),
    GAITOPT_MODEL_FIELD(joint_damping_nms_per_rad),
    GAITOPT_MODEL_FIELD(max_joint_torque_nm),
    GAITOPT_MODEL_FIELD(leg_mass_kg),
    GAITOPT_MODEL_FIELD(leg_rest_length_m),
    GAITOPT_MODEL_FIELD(leg_damping_ns_per_m),
    GAITOPT_MODEL_FIELD(leg_torsion_stiffness_nm_per_rad),
    GAITOPT_MODEL_FIELD(leg_torsion_damping_nms_per_rad),
    GAITOPT_MODEL_FIELD(rotor_inertia_kgm2),
    GAITOPT_MODEL_FIELD(torque_constant_nm_per_a),
    GAITOPT_MODEL_FIELD(winding_resistance_ohm),
    GAITOPT_MODEL_FIELD(kp_nm_per_rad),
    GAITOPT_MODEL_FIELD(kd_nms_per_rad),
    GAITOPT_MODEL_FIELD(total_mass_kg),
    GAITOPT_MODEL_FIELD(body_length_m),
    GAITOPT_MODEL_FIELD(body_height_m),
    GAITOPT_MODEL_FIELD(hip_x_m),
    GAITOPT_MODEL_FIELD(hip_z_m),
    GAITOPT_MODEL_FIELD(com_offset_x_m),
    GAITOPT_MODEL_FIELD(friction_coefficient),
    GAITOPT_MODEL_FIELD(ground_stiffness_n_per_m),
    GAITOPT_MODEL_FIELD(ground_damping_ns_per_m),
    GAITOPT_MODEL_FIELD(body_ground_damping_ns_per_m),
    GAITOPT_MODEL_FIELD(dt_s),
    GAITOPT_MODEL_FIELD(settle_s),
    GAITOPT_MODEL_FIELD(drop_height_m),
};
#undef GAITOPT_MODEL_FIELD
// A field added to ModelParams must be added above (ModelParams holds only doubles).
static_assert(sizeof(ModelParams) == kFields.size() * sizeof(double), "ModelParams field missing from kFields");

const ModelField* FindField(const std::string& name) {
  for (const ModelField& field : kFields)
    if (name == field.name) return &field;
  return nullptr;
}

}  // namespace

std::span<const ModelField> ModelFields() { return kFields; }

Result<ModelParams> ParseModelJson(const std::string& text) {
  Result<nlohmann::json> parsed = ParseJsonText(text);
  if (!parsed.ok()) return parsed.status().Prefixed("model file is ");
  const nlohmann::json document = std::move(parsed).value();
  if (!document.is_object()) return Status::InvalidArgument("model file must be a JSON object of numbers keyed by field name");
  ModelParams params;
  for (const auto& [key, value] : document.items()) {
    const ModelField* field = FindField(key);
    if (field == nullptr) return Status::InvalidArgument("model file: unknown key \"" + key + "\"");
    if (!value.is_number() || !std::isfinite(value.get<double>()))
      return Status::InvalidArgument("model file: " + key + " must be a finite number, got " + value.dump());
    params.*(field->member) = value.get<double>();
  }
  if (std::string why; !params.Valid(&why)) return Status::InvalidArgument("model file: " + why);
  return params;
}

Result<ModelParams> LoadModelFile(const std::string& path) {
  Result<std::string> text = ReadTextFile(path, "model file", kMaxJsonBytes);
  if (!text.ok()) return text.status();
  Result<ModelParams> params = ParseModelJson(*text);
  if (!params.ok()) return Status::InvalidArgument(path + ": " + params.message());
  return params;
}

std::string ModelToJson(const ModelParams& params) {
  nlohmann::ordered_json document = nlohmann::ordered_json::object();
  for (const ModelField& field : kFields) document[field.name] = params.*(field.member);
  return document.dump(2) + "\n";
}

}  // namespace gaitopt::sim
