#include "formability/formability_picture.hpp"

#include <cairo.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <string_view>

#include "figures/figure.hpp"

namespace thermoform::sim {

namespace {

constexpr int panel_px = 380;
constexpr int margin_px = 24;
constexpr int header_px = 40;
constexpr int footer_px = 34;
constexpr int legend_px = 420;
constexpr std::size_t listed_findings = 14;

/// An orthographic view: screen right and up, and the direction towards the viewer.
struct PictureView {
  const char* name;
  Eigen::Vector3d right;
  Eigen::Vector3d up;
  Eigen::Vector3d toward;
};

PictureView oblique_view(double azimuth_deg, double elevation_deg)
{
  const double az = azimuth_deg * std::numbers::pi / 180.0;
  const double el = elevation_deg * std::numbers::pi / 180.0;
  const Eigen::Vector3d toward(std::cos(el) * std::sin(az), -std::cos(el) * std::cos(az), std::sin(el));
  const Eigen::Vector3d right(std::cos(az), std::sin(az), 0.0);
  return {"oblique, from the front right", right, toward.cross(right), toward};
}

Eigen::Vector3d kind_color(const std::string& kind)
{
  static const std::map<std::string_view, Eigen::Vector3d> colors = {
      {"working_area", {0.85, 0.1, 0.1}},
      {"draw_depth", {0.85, 0.1, 0.1}},
      {"clamp_margin", {0.95, 0.45, 0.45}},
      {"undercut", {0.55, 0.2, 0.75}},
      {"shadowed", {0.75, 0.5, 0.9}},
      {"narrow_gap", {0.95, 0.55, 0.1}},
      {"draft", {0.9, 0.8, 0.1}},
      {"thin_sheet", {0.75, 0.05, 0.3}},
      {"web", {0.15, 0.35, 0.9}},
      {"unreached", {0.1, 0.75, 0.85}},
      {"unvented_pocket", {0.2, 0.7, 0.25}},
      {"stretch_beyond_compensation", {0.9, 0.2, 0.7}}};
  const auto found = colors.find(kind);
  return found == colors.end() ? Eigen::Vector3d(0.4, 0.4, 0.4) : found->second;
}

struct Projection {
  const PictureView& view;
  Eigen::Vector2d low;   // projected bounds' corner
  Eigen::Vector2d size;  // projected bounds' size, mm
  double px_per_mm;
  Eigen::Vector2d origin;  // panel's top-left in the image

  /// Image coordinates of `p`, the drawing centred in the panel.
  [[nodiscard]] Eigen::Vector2d operator()(const Eigen::Vector3d& p) const
  {
    const Eigen::Vector2d pad = 0.5 * (Eigen::Vector2d::Constant(panel_px) - size * px_per_mm);
    return {origin.x() + pad.x() + (p.dot(view.right) - low.x()) * px_per_mm,
            origin.y() + panel_px - pad.y() - (p.dot(view.up) - low.y()) * px_per_mm};
  }
};

void draw_model(cairo_t* cr, const Mold& mold, const Projection& project)
{
  const Eigen::Vector3d light = Eigen::Vector3d(-0.4, 0.3, 1.0).normalized();
  std::vector<std::pair<double, Eigen::Index>> order;
  order.reserve(static_cast<std::size_t>(mold.faces.rows()));
  for (Eigen::Index f = 0; f < mold.faces.rows(); ++f) {
    const Eigen::Vector3d c =
        (mold.vertices_mm.row(mold.faces(f, 0)) + mold.vertices_mm.row(mold.faces(f, 1)) +
         mold.vertices_mm.row(mold.faces(f, 2)))
            .transpose() /
        3.0;
    order.emplace_back(c.dot(project.view.toward), f);
  }
  std::sort(order.begin(), order.end());  // farthest first: the painter's order
  cairo_set_line_width(cr, 0.25);
  for (const auto& [depth, f] : order) {
    const Eigen::Vector3d a = mold.vertices_mm.row(mold.faces(f, 0)).transpose();
    const Eigen::Vector3d b = mold.vertices_mm.row(mold.faces(f, 1)).transpose();
    const Eigen::Vector3d c = mold.vertices_mm.row(mold.faces(f, 2)).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    if (!(n.dot(project.view.toward) > 0.0)) {
      continue;  // seen from behind
    }
    const double shade = 0.45 + 0.5 * std::max(0.0, n.dot(light));
    cairo_set_source_rgb(cr, shade, shade, shade * 0.97);
    for (const Eigen::Vector3d& p : {a, b, c}) {
      const Eigen::Vector2d q = project(p);
      cairo_line_to(cr, q.x(), q.y());
    }
    cairo_close_path(cr);
    cairo_fill_preserve(cr);
    cairo_stroke(cr);
  }
}

void draw_markers(cairo_t* cr, const std::vector<FormabilityFinding>& findings, const Projection& project)
{
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 10);
  // Worst last, so it is drawn on top.
  for (std::size_t i = findings.size(); i-- > 0;) {
    const FormabilityFinding& f = findings[i];
    const Eigen::Vector2d q = project(f.position_mm);
    const Eigen::Vector3d rgb = kind_color(f.kind);
    cairo_new_path(cr);
    cairo_arc(cr, q.x(), q.y(), f.severity == FindingSeverity::note ? 5.0 : 8.0, 0.0, 2.0 * std::numbers::pi);
    cairo_set_source_rgb(cr, rgb.x(), rgb.y(), rgb.z());
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_set_line_width(cr, 1.2);
    cairo_stroke(cr);
    if (i < listed_findings) {
      cairo_move_to(cr, q.x() + 9, q.y() - 6);
      cairo_show_text(cr, fmt::format("{}", i + 1).c_str());
    }
  }
}

std::string shortened(const std::string& text, std::size_t length)
{
  return text.size() <= length ? text : text.substr(0, length - 3) + "...";
}

}  // namespace

void write_formability_png(const std::filesystem::path& path, const Mold& mold,
                           const std::vector<FormabilityFinding>& findings, const std::string& title)
{
  const std::array<PictureView, 2> views = {
      PictureView{"from above", Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()},
      oblique_view(30.0, 35.0)};
  // One scale for both views (orthographic), so one scale bar serves both.
  double px_per_mm = std::numeric_limits<double>::infinity();
  std::array<Eigen::Vector2d, 2> low;
  std::array<Eigen::Vector2d, 2> size;
  for (std::size_t k = 0; k < views.size(); ++k) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d hi = -lo;
    for (Eigen::Index v = 0; v < mold.vertices_mm.rows(); ++v) {
      const Eigen::Vector3d p = mold.vertices_mm.row(v).transpose();
      const Eigen::Vector2d q(p.dot(views[k].right), p.dot(views[k].up));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    size[k] = (hi - lo).cwiseMax(1e-6);
    px_per_mm = std::min(px_per_mm, (panel_px - 2.0 * margin_px) / size[k].maxCoeff());
    low[k] = lo;
  }
  const int width = 2 * panel_px + legend_px;
  const int height = header_px + panel_px + footer_px;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 0.98, 0.98, 0.96);
  cairo_paint(cr);

  int errors = 0;
  int warnings = 0;
  int notes = 0;
  for (const FormabilityFinding& f : findings) {
    (f.severity == FindingSeverity::error     ? errors
     : f.severity == FindingSeverity::warning ? warnings
                                              : notes)++;
  }
  figure::draw_title(cr, fmt::format("Formability: {} ({} error(s), {} warning(s), {} note(s))", title,
                                     errors, warnings, notes));
  for (std::size_t k = 0; k < views.size(); ++k) {
    const Projection project{views[k], low[k], size[k], px_per_mm,
                             Eigen::Vector2d(static_cast<double>(k) * panel_px, header_px)};
    cairo_save(cr);
    cairo_rectangle(cr, project.origin.x(), project.origin.y(), panel_px, panel_px);
    cairo_clip(cr);
    draw_model(cr, mold, project);
    draw_markers(cr, findings, project);
    cairo_restore(cr);
    cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_ITALIC, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 11);
    cairo_move_to(cr, project.origin.x() + margin_px, project.origin.y() + 14);
    cairo_show_text(cr, views[k].name);
  }
  figure::draw_scale_bar(cr, margin_px, header_px + panel_px + 18, px_per_mm, 0.4 * panel_px);

  // The legend: the kinds present, then the findings by number.
  double y = header_px + 16;
  const double x = 2.0 * panel_px + 8;
  std::map<std::string, int> kinds;
  for (const FormabilityFinding& f : findings) {
    ++kinds[f.kind];
  }
  if (findings.empty()) {
    (void)figure::draw_legend_row(cr, x, y, {{Eigen::Vector3d(0.6, 0.8, 0.6), "no findings", false, true}});
  }
  for (const auto& [kind, count] : kinds) {
    (void)figure::draw_legend_row(cr, x, y,
                                  {{kind_color(kind), fmt::format("{} ({})", kind, count), false, true}});
    y += 17;
  }
  y += 8;
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 10);
  for (std::size_t i = 0; i < std::min(findings.size(), listed_findings); ++i) {
    cairo_move_to(cr, x, y);
    cairo_show_text(cr, fmt::format("{}. {}: {}", i + 1, base::name_of(findings[i].severity),
                                    shortened(findings[i].message, 68))
                            .c_str());
    y += 14;
  }
  if (findings.size() > listed_findings) {
    cairo_move_to(cr, x, y);
    cairo_show_text(
        cr, fmt::format("... and {} more in formability.json", findings.size() - listed_findings).c_str());
  }
  cairo_destroy(cr);
  figure::write_png(surface, path.string());
}

}  // namespace thermoform::sim
