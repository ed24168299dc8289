// SynthOptionsFromMetadata: a dataset's generator options read back from
// its metadata.json (core/data/ict_synth.h).
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>

#include "absl/strings/str_cat.h"
#include "core/data/ict_synth.h"
#include "core/util/status_macros.h"

namespace facetune {

absl::StatusOr<SynthOptions> SynthOptionsFromMetadata(
    const std::string& json_text) {
  const nlohmann::json meta =
      nlohmann::json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (meta.is_discarded() || !meta.is_object()) {
    return absl::InvalidArgumentError("metadata.json is not a JSON object");
  }
  // The string at meta[key], or "" when absent or not a string.
  const auto text = [&](const char* key) -> std::string {
    const auto it = meta.find(key);
    return it != meta.end() && it->is_string() ? it->get<std::string>() : "";
  };
  if (text("generator") != "facetune ict-coupled") {
    return absl::InvalidArgumentError(
        "metadata.json: \"generator\" is not \"facetune ict-coupled\"");
  }
  SynthOptions o;
  std::string missing;
  // Reads meta[section][key] into *field when present with the right type.
  const auto read = [&](const nlohmann::json& section, const char* key,
                        auto* field) {
    const auto it = section.find(key);
    if (it == section.end() || !(it->is_number() || it->is_boolean())) {
      if (missing.empty()) missing = key;
      return;
    }
    *field = it->get<std::decay_t<decltype(*field)>>();
  };
  read(meta, "seed", &o.seed);
  const nlohmann::json& opt =
      meta.contains("options") ? meta["options"] : nlohmann::json::object();
  read(opt, "subjects", &o.subjects);
  read(opt, "identity_sigma", &o.identity_sigma);
  read(opt, "scale_gain", &o.scale_gain);
  read(opt, "scale_exponent", &o.scale_exponent);
  read(opt, "rotation_gain", &o.rotation_gain);
  read(opt, "smoothing_iterations", &o.smoothing_iterations);
  read(opt, "min_scale", &o.min_scale);
  read(opt, "max_scale", &o.max_scale);
  read(opt, "max_rotation_deg", &o.max_rotation_deg);
  read(opt, "pivot_shift_mm", &o.pivot_shift_mm);
  read(opt, "intensity_sigma", &o.intensity_sigma);
  read(opt, "asymmetry_sigma", &o.asymmetry_sigma);
  if (meta.contains("law")) {
    ASSIGN_OR_RETURN(o.law, ParseCouplingLaw(text("law")));
    const nlohmann::json& b =
        meta.contains("law_b") ? meta["law_b"] : nlohmann::json::object();
    LawBOptions& l = o.law_b;
    read(b, "warp_degree", &l.warp_degree);
    read(b, "stretch_exponent", &l.stretch_exponent);
    read(b, "min_stretch", &l.min_stretch);
    read(b, "max_stretch", &l.max_stretch);
    read(b, "warp_rotation_gain", &l.warp_rotation_gain);
    read(b, "max_warp_rotation_deg", &l.max_warp_rotation_deg);
    read(b, "tissue_mm", &l.tissue_mm);
    read(b, "tissue_gain", &l.tissue_gain);
    read(b, "min_tissue_mm", &l.min_tissue_mm);
    read(b, "max_tissue_mm", &l.max_tissue_mm);
    read(b, "max_bulge_mm", &l.max_bulge_mm);
    read(b, "max_thinning_mm", &l.max_thinning_mm);
    read(b, "hinge_gain", &l.hinge_gain);
    read(b, "axis_tilt_gain", &l.axis_tilt_gain);
    read(b, "max_axis_tilt_deg", &l.max_axis_tilt_deg);
  }
  if (meta.contains("expression_set")) {
    ASSIGN_OR_RETURN(o.expressions, ParseExpressionSet(text("expression_set")));
  }
  if (meta.contains("scan_noise")) {
    read(meta["scan_noise"], "sigma_mm", &o.noise_mm);
  }
  if (!missing.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "metadata.json: missing or non-numeric \"", missing, "\""));
  }
  return o;
}

}  // namespace facetune
