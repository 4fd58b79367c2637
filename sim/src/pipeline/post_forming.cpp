#include "pipeline/post_forming.hpp"

#include <fmt/format.h>

#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>

#include "thermoform/sim/errors.hpp"

#include "color_error/color_error.hpp"
#include "distance/mold_distance.hpp"
#include "formability/simulation_findings.hpp"
#include "gltf/formed_gltf.hpp"
#include "kit/kit.hpp"
#include "mesh/mold_loader.hpp"
#include "pattern/pattern_output.hpp"
#include "pattern/previews.hpp"
#include "pockets/user_vents.hpp"
#include "pockets/vented_model.hpp"
#include "preview/preview.hpp"

namespace thermoform::sim {
namespace {

class Stopwatch {
 public:
  double lap()
  {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// The fabrication kit around `model` (as loaded) and `vented` (its channels cut) into DIR/kit/
/// (docs/kit.md). Returns the vented model with its pin holes,
/// or nothing when there is no kit for it (the reason in the summary and the warnings).
std::optional<Mold> write_kit_stage(const std::filesystem::path& dir, const Mold& model, const Mold& vented,
                                    const std::vector<Vent>& vents, const MachineProfile& machine,
                                    const std::string& title, PostFormingResult& r)
{
  Stopwatch watch;
  r.kit = KitSummary{};
  try {
    Kit kit = build_kit(model, vented, vents, machine, title);
    write_kit_files(dir / "kit", kit, machine, title);
    r.warnings.insert(r.warnings.end(), kit.warnings.begin(), kit.warnings.end());
    kit.summary.files = {"kit/plate.stl", "kit/spacer.stl", "kit/kit.3mf", "kit/assembly.png"};
    for (const std::string& file : kit.summary.files) {
      r.files.push_back((dir / file).string());
    }
    r.kit = kit.summary;
    r.kit_seconds = watch.lap();
    return std::move(kit.model);
  } catch (const InputError& e) {
    r.kit->reason = e.what();
    r.warnings.push_back(fmt::format("kit not written: {}", e.what()));
    r.kit_seconds = watch.lap();
    return std::nullopt;
  }
}

}  // namespace

PostFormingStages::PostFormingStages(SheetMesh sheet, PostFormingOptions options)
    : sheet_(std::move(sheet)), options_(std::move(options)), tracker_(sheet_)
{
}

const PatternTexture& PostFormingStages::texture(const Mold& mold)
{
  if (!texture_) {
    texture_ = std::make_unique<PatternTexture>(choose_pattern_texture(mold, options_.texture));
  }
  return *texture_;
}

PostFormingResult PostFormingStages::pockets_and_vents(const Mold& mold, const CollisionTarget& target,
                                                       const FormedSheet& formed,
                                                       const MachineProfile& machine,
                                                       const MaterialProfile& material)
{
  PostFormingResult r;
  Stopwatch watch;
  r.forest = tracker_.forest(formed.positions_mm);
  mark_plate_vented(r.forest, sheet_.triangles, formed.positions_mm, machine.plate_hole_pitch_mm,
                    machine.working_area_x_mm, machine.working_area_y_mm, target);
  measure_pocket_gaps(r.forest, target);
  merge_small_pockets(r.forest, options_.vent_threshold_mm3, sliver_gap_mm(material.thickness_mm));
  r.pockets_seconds = tracker_.seconds() + watch.lap();
  r.pockets_raw = r.forest.raw_count();
  r.pockets_kept = r.forest.kept_count();
  r.vent_plan = options_.user_vents ? plan_user_vents(*options_.user_vents, r.forest, formed, target, machine,
                                                      mold.placement, options_.vent)
                                    : place_vents(r.forest, formed.positions_mm, target, machine,
                                                  mold.placement, options_.vent);
  r.pockets_plate_vented = r.vent_plan.plate_vented_pockets;
  r.vents_seconds = watch.lap();
  return r;
}

PostFormingResult PostFormingStages::write(const std::filesystem::path& dir, const Mold& mold,
                                           const CollisionTarget& target, const FormedSheet& formed,
                                           const MachineProfile& machine, const MaterialProfile& material)
{
  const PatternTexture& tex = texture(mold);
  PostFormingResult r = pockets_and_vents(mold, target, formed, machine, material);
  r.warnings.insert(r.warnings.end(), tex.notes.begin(), tex.notes.end());
  Stopwatch watch;
  const auto pockets_json = dir / "air_pockets.json";
  write_air_pockets_json(pockets_json.string(), r.forest, options_.vent_threshold_mm3);
  r.files.push_back(pockets_json.string());

  if (!options_.vents) {
    if (!r.vent_plan.vents.empty()) {
      r.warnings.push_back(
          fmt::format("--no-vents: {} air pocket(s) would need a vent; none cut", r.vent_plan.vents.size()));
    }
    r.vent_plan.vents.clear();
  }
  r.vent_count = static_cast<int>(r.vent_plan.vents.size());
  r.warnings.insert(r.warnings.end(), r.vent_plan.warnings.begin(), r.vent_plan.warnings.end());
  const auto vents_json = dir / "vents.json";
  write_vents_json(vents_json.string(), r.vent_plan, machine);
  r.files.push_back(vents_json.string());
  r.vents_seconds += watch.lap();
  const std::string kit_title = options_.title.empty() ? mold.source_path : options_.title;

  if (options_.vents) {
    const auto stl = dir / "vented_model.stl";
    try {
      VentedModel vented = cut_vent_channels(mold, r.vent_plan.vents, machine);
      r.model_volume_mm3 = vented.model_volume_mm3;
      r.vented_model_volume_mm3 = vented.vented_volume_mm3;
      if (options_.kit) {
        if (auto with_pin_holes =
                write_kit_stage(dir, mold, vented.mold, r.vent_plan.vents, machine, kit_title, r)) {
          vented.mold = std::move(*with_pin_holes);
        }
      }
      write_stl(vented.mold, stl, true);
      r.files.push_back(stl.string());
    } catch (const InputError& e) {
      if (options_.kit && !r.kit) {
        r.kit = KitSummary{};
        r.kit->reason = e.what();
        r.warnings.push_back(fmt::format("kit not written: {}", e.what()));
      }
      // The pattern is still right for such a model; only the boolean needs a clean solid.
      if (r.vent_plan.vents.empty()) {
        write_stl(mold, stl, true);
        r.files.push_back(stl.string());
        r.warnings.push_back(
            fmt::format("no vents needed; vented_model.stl is the model as loaded ({})", e.what()));
      } else {
        r.warnings.push_back(
            fmt::format("vented_model.stl not written: {}; drill the {} vent(s) of vents.json by hand",
                        e.what(), r.vent_plan.vents.size()));
      }
    }
    r.vented_model_seconds = watch.lap() - r.kit_seconds;
  } else if (options_.kit) {
    // Without vents there is no vented_model.stl: the model with its pin holes is in kit/kit.3mf only.
    (void)write_kit_stage(dir, mold, mold, {}, machine, kit_title, r);
    (void)watch.lap();
  }

  const Pattern pattern = compute_pattern(formed, mold, target, tex, options_.pattern);
  r.pattern_seconds = watch.lap();
  r.pattern_width_px = pattern.width_px;
  r.pattern_height_px = pattern.height_px;
  r.pattern_dpi = pattern.dpi;
  r.pattern_passes = pattern.passes;
  r.warnings.insert(r.warnings.end(), pattern.warnings.begin(), pattern.warnings.end());
  if (pattern.passes > 1) {
    r.warnings.push_back(fmt::format("the stretched regions need {} print passes (pattern_pass_1..{}.tiff)",
                                     pattern.passes, pattern.passes));
  }
  r.findings = simulation_findings({mold, target, formed, machine, material, &r.forest, &r.vent_plan,
                                    &pattern, options_.pattern.max_passes});
  r.findings_seconds = watch.lap();
  const auto png = dir / "pattern.png";
  write_pattern_png(png.string(), pattern);
  r.files.push_back(png.string());
  for (const std::string& tiff : write_pattern_tiffs(dir.string(), pattern)) {
    r.files.push_back(tiff);
  }
  const auto pdf = dir / "pattern.pdf";
  write_pattern_pdf(pdf.string(), pattern, options_.title.empty() ? mold.source_path : options_.title);
  r.files.push_back(pdf.string());
  const auto stretch = dir / "stretch_map.png";
  write_stretch_map_png(stretch.string(), pattern);
  r.files.push_back(stretch.string());
  const auto preview = dir / "vents_preview.png";
  write_vents_preview_png(preview.string(), mold, sheet_, r.forest, r.vent_plan);
  r.files.push_back(preview.string());
  r.outputs_seconds = watch.lap();

  // A quarter of the sheet's thickness is marked thin on the colour-error map.
  const ColorError error =
      predict_color_error(pattern, formed, mold, options_.pattern.compensate, 0.25 * material.thickness_mm);
  r.color_error = {error.threshold_de,
                   error.compensated.mean_de,
                   error.compensated.p95_de,
                   error.compensated.fraction_above,
                   error.uncompensated.mean_de,
                   error.uncompensated.p95_de,
                   error.uncompensated.fraction_above,
                   error.plan_compensates,
                   error.model_area_mm2,
                   error.unreached_area_mm2};
  // The rendered pictures need an OpenGL context; without one the plan's own outputs still stand.
  auto rendered = [&](const std::filesystem::path& path, const std::function<void()>& write) {
    try {
      write();
      r.files.push_back(path.string());
    } catch (const std::runtime_error& e) {
      r.warnings.push_back(fmt::format("{} not written: {}", path.filename().string(), e.what()));
    }
  };
  const auto color_error_png = dir / "color_error.png";
  rendered(color_error_png, [&] { write_color_error_png(color_error_png.string(), error, formed, mold); });
  r.color_error_seconds = watch.lap();

  const auto preview_png = dir / "preview.png";
  rendered(preview_png, [&] {
    write_preview_png(preview_png.string(), render_preview(formed, pattern, mold, tex, target),
                      options_.title.empty() ? mold.source_path : options_.title);
  });
  r.preview_seconds = watch.lap();
  const auto glb = dir / "formed.glb";
  write_formed_glb(glb.string(), formed, formed_appearance(pattern),
                   Eigen::Vector2d(pattern.x_min_mm, pattern.y_max_mm - pattern.height_mm()),
                   Eigen::Vector2d(pattern.x_min_mm + pattern.width_mm(), pattern.y_max_mm), mold);
  r.files.push_back(glb.string());
  r.gltf_seconds = watch.lap();
  return r;
}

nlohmann::json post_forming_summary_json(const PostFormingSummary& r, bool with_timings)
{
  nlohmann::json j = {
      {"air_pockets",
       {{"raw", r.pockets_raw}, {"after_merging", r.pockets_kept}, {"plate_vented", r.pockets_plate_vented}}},
      {"vents",
       {{"count", r.vent_count},
        {"model_volume_mm3", r.model_volume_mm3},
        {"vented_model_volume_mm3", r.vented_model_volume_mm3}}},
      {"pattern",
       {{"width_px", r.pattern_width_px},
        {"height_px", r.pattern_height_px},
        {"dpi", r.pattern_dpi},
        {"passes", r.pattern_passes}}}};
  const ColorErrorSummary& e = r.color_error;
  j["color_error"] = {
      {"threshold_de", e.threshold_de},
      {"compensated",
       {{"mean_de", e.mean_de}, {"p95_de", e.p95_de}, {"area_fraction_above", e.fraction_above}}},
      {"uncompensated",
       {{"mean_de", e.mean_de_uncompensated},
        {"p95_de", e.p95_de_uncompensated},
        {"area_fraction_above", e.fraction_above_uncompensated}}},
      {"plan", e.plan_compensates ? "compensated" : "uncompensated"},
      {"model_area_mm2", e.model_area_mm2},
      {"unreached_area_mm2", e.unreached_area_mm2},
      {"unreached_fraction", e.model_area_mm2 > 0 ? e.unreached_area_mm2 / e.model_area_mm2 : 0.0}};
  if (r.kit) {
    j["kit"] = kit_summary_json(*r.kit);
  }
  if (with_timings) {
    j["stage_seconds"] = {{"air_pockets", r.pockets_seconds},       {"vents", r.vents_seconds},
                          {"vented_model", r.vented_model_seconds}, {"pattern", r.pattern_seconds},
                          {"pattern_outputs", r.outputs_seconds},   {"color_error", r.color_error_seconds},
                          {"preview", r.preview_seconds},           {"formed_glb", r.gltf_seconds},
                          {"formability", r.findings_seconds}};
    if (r.kit) {
      j["stage_seconds"]["kit"] = r.kit_seconds;
    }
  }
  return j;
}

nlohmann::json kit_summary_json(const KitSummary& kit)
{
  if (!kit.written) {
    return {{"written", false}, {"reason", kit.reason}};
  }
  auto xyz = [](const Eigen::Vector3d& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); };
  nlohmann::json pins = nlohmann::json::array();
  for (const KitPin& pin : kit.pins) {
    pins.push_back({{"plate_hole", {pin.hole_i, pin.hole_j}},
                    {"machine_mm", xyz(pin.machine_mm)},
                    {"model", xyz(pin.model)}});
  }
  nlohmann::json drains = nlohmann::json::array();
  for (const KitVentDrain& drain : kit.drains) {
    nlohmann::json d = {{"pocket_id", drain.pocket_id},
                        {"exit_mm", {drain.exit_mm.x(), drain.exit_mm.y()}},
                        {"route", drain.route}};
    if (drain.route == "over_hole" || drain.route == "groove") {
      d["plate_hole"] = {drain.hole_i, drain.hole_j};
      d["groove_length_mm"] = drain.groove_length_mm;
    }
    drains.push_back(d);
  }
  return {{"written", true},
          {"files", kit.files},
          {"spacer_height_mm", kit.spacer_height_mm},
          {"plate",
           {{"x_mm", kit.plate_x_mm}, {"y_mm", kit.plate_y_mm}, {"thickness_mm", kit.plate_thickness_mm}}},
          {"clearances",
           {{"fit_clearance_mm", kit.fit_clearance_mm},
            {"pin_diameter_mm", kit.pin_diameter_mm},
            {"plate_hole_diameter_mm", kit.plate_hole_diameter_mm},
            {"model_hole_diameter_mm", kit.model_hole_diameter_mm},
            {"model_hole_depth_mm", kit.model_hole_depth_mm},
            {"pin_length_mm", kit.pin_length_mm}}},
          {"footprint",
           {{"area_mm2", kit.footprint_area_mm2},
            {"diameter_mm", kit.footprint_diameter_mm},
            {"flat", kit.footprint_flat}}},
          {"pin_distance_mm", kit.pin_distance_mm},
          {"pins", pins},
          {"vent_drains", drains}};
}

}  // namespace thermoform::sim
