// The kit's files: the parts as STL, the assembly as 3MF (lib3mf) and an exploded picture (cairo).
#include <Model/COM/NMR_DLLInterfaces.h>
#include <cairo.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <system_error>
#include <tuple>

#include "thermoform/sim/errors.hpp"

#include "figures/figure.hpp"
#include "kit/kit.hpp"
#include "mesh/mold_loader.hpp"
#include "output/output_file.hpp"

namespace thermoform::sim {
namespace {

constexpr double kExplodeGapMm = 12.0;  // the picture's gap between two parts

Mold as_mold(const Solid& solid)
{
  Mold mold;
  mold.vertices_mm = solid.vertices;
  mold.faces = solid.faces;
  return mold;
}

/// Releases a lib3mf instance at the end of its scope.
struct Released {
  NMR::PLib3MFBase* instance = nullptr;
  ~Released()
  {
    if (instance != nullptr) {
      NMR::lib3mf_release(instance);
    }
  }
};

void check_3mf(LIB3MFRESULT result, const std::filesystem::path& path, const char* step)
{
  if (result != LIB3MF_OK) {
    throw InputError(fmt::format("{}: cannot write the 3MF ({} failed, code {:#x})", path.string(), step,
                                 static_cast<unsigned>(result)));
  }
}

}  // namespace

void write_kit_3mf(const std::filesystem::path& path, const Kit& kit)
{
  NMR::PLib3MFModel* model = nullptr;
  check_3mf(NMR::lib3mf_createmodel(&model), path, "createmodel");
  Released model_guard{model};
  check_3mf(NMR::lib3mf_model_setunit(model, NMR::MODELUNIT_MILLIMETER), path, "setunit");
  // One translation for all three puts the assembly's lowest corner at the printer's origin, where a
  // slicer expects parts; the meshes themselves stay in the machine frame (docs/kit.md).
  const Eigen::Vector3d lo = kit.plate.vertices.colwise().minCoeff().transpose();
  NMR::MODELTRANSFORM shift{};
  for (int r = 0; r < 3; ++r) {
    shift.m_fFields[r][r] = 1.0f;
    shift.m_fFields[r][3] = static_cast<float>(-lo[r]);
  }
  const std::array<std::pair<const char*, Solid>, 3> parts = {std::pair{"plate", kit.plate},
                                                              std::pair{"spacer", kit.spacer},
                                                              std::pair{"model", solid_of(kit.model)}};
  for (const auto& [name, solid] : parts) {
    NMR::PLib3MFModelMeshObject* mesh = nullptr;
    check_3mf(NMR::lib3mf_model_addmeshobject(model, &mesh), path, "addmeshobject");
    Released mesh_guard{mesh};
    check_3mf(NMR::lib3mf_object_setnameutf8(mesh, name), path, "setname");
    std::vector<NMR::MODELMESHVERTEX> vertices(static_cast<std::size_t>(solid.vertices.rows()));
    for (Eigen::Index v = 0; v < solid.vertices.rows(); ++v) {
      for (int k = 0; k < 3; ++k) {
        vertices[static_cast<std::size_t>(v)].m_fPosition[k] = static_cast<float>(solid.vertices(v, k));
      }
    }
    std::vector<NMR::MODELMESHTRIANGLE> triangles(static_cast<std::size_t>(solid.faces.rows()));
    for (Eigen::Index f = 0; f < solid.faces.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        triangles[static_cast<std::size_t>(f)].m_nIndices[k] = static_cast<DWORD>(solid.faces(f, k));
      }
    }
    check_3mf(NMR::lib3mf_meshobject_setgeometry(mesh, vertices.data(), static_cast<DWORD>(vertices.size()),
                                                 triangles.data(), static_cast<DWORD>(triangles.size())),
              path, "setgeometry");
    NMR::PLib3MFModelBuildItem* item = nullptr;
    check_3mf(NMR::lib3mf_model_addbuilditem(model, mesh, &shift, &item), path, "addbuilditem");
    Released item_guard{item};
  }
  NMR::PLib3MFModelWriter* writer = nullptr;
  check_3mf(NMR::lib3mf_model_querywriter(model, "3mf", &writer), path, "querywriter");
  Released writer_guard{writer};
  detail::PendingFile pending(path.string());
  check_3mf(NMR::lib3mf_writer_writetofileutf8(writer, pending.temp_path().c_str()), path, "writetofile");
  pending.commit();
}

std::vector<std::pair<std::string, Solid>> read_kit_3mf(const std::filesystem::path& path)
{
  NMR::PLib3MFModel* model = nullptr;
  check_3mf(NMR::lib3mf_createmodel(&model), path, "createmodel");
  Released model_guard{model};
  NMR::PLib3MFModelReader* reader = nullptr;
  check_3mf(NMR::lib3mf_model_queryreader(model, "3mf", &reader), path, "queryreader");
  Released reader_guard{reader};
  check_3mf(NMR::lib3mf_reader_readfromfileutf8(reader, path.string().c_str()), path, "readfromfile");
  NMR::PLib3MFModelBuildItemIterator* items = nullptr;
  check_3mf(NMR::lib3mf_model_getbuilditems(model, &items), path, "getbuilditems");
  Released items_guard{items};
  std::vector<std::pair<std::string, Solid>> parts;
  BOOL more = 0;
  while (NMR::lib3mf_builditemiterator_movenext(items, &more) == LIB3MF_OK && more) {
    NMR::PLib3MFModelBuildItem* item = nullptr;
    check_3mf(NMR::lib3mf_builditemiterator_getcurrent(items, &item), path, "getcurrent");
    Released item_guard{item};
    NMR::PLib3MFModelObjectResource* object = nullptr;
    check_3mf(NMR::lib3mf_builditem_getobjectresource(item, &object), path, "getobjectresource");
    Released object_guard{object};
    NMR::MODELTRANSFORM transform{};
    check_3mf(NMR::lib3mf_builditem_getobjecttransform(item, &transform), path, "getobjecttransform");
    char name[64] = {};
    ULONG needed = 0;
    check_3mf(NMR::lib3mf_object_getnameutf8(object, name, sizeof(name), &needed), path, "getname");
    DWORD vertex_count = 0, triangle_count = 0;
    check_3mf(NMR::lib3mf_meshobject_getvertexcount(object, &vertex_count), path, "getvertexcount");
    check_3mf(NMR::lib3mf_meshobject_gettrianglecount(object, &triangle_count), path, "gettrianglecount");
    std::vector<NMR::MODELMESHVERTEX> vertices(vertex_count);
    std::vector<NMR::MODELMESHTRIANGLE> triangles(triangle_count);
    check_3mf(NMR::lib3mf_meshobject_getvertices(object, vertices.data(), vertex_count, nullptr), path,
              "getvertices");
    check_3mf(NMR::lib3mf_meshobject_gettriangleindices(object, triangles.data(), triangle_count, nullptr),
              path, "gettriangleindices");
    Solid solid;
    solid.vertices.resize(vertex_count, 3);
    for (DWORD v = 0; v < vertex_count; ++v) {
      for (int r = 0; r < 3; ++r) {
        double x = transform.m_fFields[r][3];
        for (int c = 0; c < 3; ++c) {
          x += static_cast<double>(transform.m_fFields[r][c]) * vertices[v].m_fPosition[c];
        }
        solid.vertices(v, r) = x;
      }
    }
    solid.faces.resize(triangle_count, 3);
    for (DWORD f = 0; f < triangle_count; ++f) {
      for (int k = 0; k < 3; ++k) {
        solid.faces(f, k) = static_cast<int>(triangles[f].m_nIndices[k]);
      }
    }
    parts.emplace_back(std::string(name), std::move(solid));
  }
  return parts;
}

void write_assembly_png(const std::filesystem::path& path, const Kit& kit, const MachineProfile& machine,
                        const std::string& title)
{
  const double spacer = machine.kit.spacer_height_mm;
  // Exploded along z: each part moved by its own offset; a point belongs to the part its z lies in.
  auto offset_of = [&](double z) {
    return z >= -1e-9 ? kExplodeGapMm : (z >= -spacer ? 0.0 : -kExplodeGapMm);
  };
  struct Part {
    const Solid* solid;
    double offset;
    Eigen::Vector3d color;
    const char* label;
  };
  const Solid model = solid_of(kit.model);
  const std::array<Part, 3> parts = {
      Part{&kit.plate, -kExplodeGapMm, {0.55, 0.62, 0.72}, "fixing plate"},
      Part{&kit.spacer, 0.0, {0.93, 0.72, 0.35}, "spacer with pins"},
      Part{&model, kExplodeGapMm, {0.82, 0.82, 0.8}, "model (vented, pin holes)"}};
  double x_lo = 1e300, x_hi = -1e300, z_lo = 1e300, z_hi = -1e300;
  for (const Part& part : parts) {
    x_lo = std::min(x_lo, part.solid->vertices.col(0).minCoeff());
    x_hi = std::max(x_hi, part.solid->vertices.col(0).maxCoeff());
    z_lo = std::min(z_lo, part.solid->vertices.col(2).minCoeff() + part.offset);
    z_hi = std::max(z_hi, part.solid->vertices.col(2).maxCoeff() + part.offset);
  }
  const double px_per_mm = std::clamp(700.0 / std::max(x_hi - x_lo, z_hi - z_lo), 2.0, 12.0);
  constexpr double kMargin = 30.0, kTitle = 40.0, kLegend = 230.0, kScale = 50.0;
  const int w = static_cast<int>((x_hi - x_lo) * px_per_mm + 2 * kMargin + kLegend);
  const int h = static_cast<int>((z_hi - z_lo) * px_per_mm + 2 * kMargin + kTitle + kScale);
  auto px = [&](double x, double z) {
    return Eigen::Vector2d(kMargin + (x - x_lo) * px_per_mm, kTitle + kMargin + (z_hi - z) * px_per_mm);
  };
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  // Front view (looking along +y): far faces first, shaded by how much they face the viewer.
  for (const Part& part : parts) {
    const Solid& s = *part.solid;
    std::vector<std::pair<double, Eigen::Index>> order;
    for (Eigen::Index f = 0; f < s.faces.rows(); ++f) {
      order.emplace_back(
          -(s.vertices(s.faces(f, 0), 1) + s.vertices(s.faces(f, 1), 1) + s.vertices(s.faces(f, 2), 1)), f);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [depth, f] : order) {
      const Eigen::Vector3d a = s.vertices.row(s.faces(f, 0)).transpose();
      const Eigen::Vector3d b = s.vertices.row(s.faces(f, 1)).transpose();
      const Eigen::Vector3d c = s.vertices.row(s.faces(f, 2)).transpose();
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      if (!(n.y() < 0.0)) {
        continue;
      }
      const double shade = 0.55 + 0.45 * std::abs(n.y()) + 0.1 * n.z();
      const Eigen::Vector3d rgb = (shade * part.color).cwiseMin(1.0);
      cairo_set_source_rgb(cr, rgb.x(), rgb.y(), rgb.z());
      for (const Eigen::Vector3d& q : {a, b, c}) {
        const Eigen::Vector2d p = px(q.x(), q.z() + part.offset);
        cairo_line_to(cr, p.x(), p.y());
      }
      cairo_close_path(cr);
      cairo_fill_preserve(cr);
      cairo_set_line_width(cr, 0.4);
      cairo_stroke(cr);
    }
  }
  // The pins' axes through all three parts (where each pin goes in), and the vent paths.
  const double dash[] = {4.0, 3.0};
  cairo_set_source_rgb(cr, 0.1, 0.45, 0.1);
  cairo_set_line_width(cr, 1.5);
  cairo_set_dash(cr, dash, 2, 0.0);
  for (const KitPin& pin : kit.summary.pins) {
    const Eigen::Vector2d top = px(pin.machine_mm.x(), kExplodeGapMm + machine.kit.pin_length_mm + 2.0);
    const Eigen::Vector2d bottom =
        px(pin.machine_mm.x(), -spacer - machine.kit.plate_thickness_mm - kExplodeGapMm - 2.0);
    cairo_move_to(cr, top.x(), top.y());
    cairo_line_to(cr, bottom.x(), bottom.y());
  }
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0.0);
  cairo_set_source_rgb(cr, 0.85, 0.1, 0.1);
  cairo_set_line_width(cr, 2.0);
  for (const VentPath& path_points : kit.vent_paths) {
    for (std::size_t i = 0; i < path_points.points.size(); ++i) {
      const Eigen::Vector3d& q = path_points.points[i];
      const Eigen::Vector2d p = px(q.x(), q.z() + offset_of(q.z()));
      i == 0 ? cairo_move_to(cr, p.x(), p.y()) : cairo_line_to(cr, p.x(), p.y());
    }
    cairo_stroke(cr);
  }
  // Title, legend, scale.
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 15);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, kMargin, 26);
  cairo_show_text(
      cr, fmt::format("Fabrication kit: {} (front view, exploded by {:g} mm)", title, kExplodeGapMm).c_str());
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 12);
  const double legend_x = w - kLegend + 10;
  double legend_y = kTitle + kMargin;
  for (const Part& part : parts) {
    cairo_set_source_rgb(cr, part.color.x(), part.color.y(), part.color.z());
    cairo_rectangle(cr, legend_x, legend_y - 10, 14, 12);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, legend_x + 20, legend_y);
    cairo_show_text(cr, part.label);
    legend_y += 20;
  }
  for (const auto& [label, r, g, b] : {std::tuple{"pin axis (plate hole)", 0.1, 0.45, 0.1},
                                       std::tuple{"vent path to a plate hole", 0.85, 0.1, 0.1}}) {
    cairo_set_source_rgb(cr, r, g, b);
    cairo_move_to(cr, legend_x, legend_y - 4);
    cairo_line_to(cr, legend_x + 14, legend_y - 4);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, legend_x + 20, legend_y);
    cairo_show_text(cr, label);
    legend_y += 20;
  }
  legend_y += 10;
  for (const std::string& line :
       {fmt::format("spacer {:g} mm, plate {:g} mm", spacer, machine.kit.plate_thickness_mm),
        fmt::format("pins {:.2f} mm x {:g} mm", kit.summary.pin_diameter_mm, machine.kit.pin_length_mm),
        fmt::format("holes {:.2f} mm, clearance {:g} mm", machine.plate_hole_diameter_mm,
                    machine.kit.fit_clearance_mm)}) {
    cairo_move_to(cr, legend_x, legend_y);
    cairo_show_text(cr, line.c_str());
    legend_y += 16;
  }
  const double bar_mm = x_hi - x_lo > 60.0 ? 20.0 : 10.0;
  const double bar_y = h - kScale / 2.0;
  cairo_set_line_width(cr, 3.0);
  cairo_move_to(cr, kMargin, bar_y);
  cairo_line_to(cr, kMargin + bar_mm * px_per_mm, bar_y);
  cairo_stroke(cr);
  cairo_move_to(cr, kMargin + bar_mm * px_per_mm + 8, bar_y + 4);
  cairo_show_text(cr, fmt::format("{:g} mm", bar_mm).c_str());
  cairo_destroy(cr);
  figure::write_png(surface, path.string());
}

void write_kit_files(const std::filesystem::path& kit_dir, const Kit& kit, const MachineProfile& machine,
                     const std::string& title)
{
  std::error_code ec;
  std::filesystem::create_directories(kit_dir, ec);
  if (ec) {
    throw InputError(fmt::format("{}: cannot create ({})", kit_dir.string(), ec.message()));
  }
  write_stl(as_mold(kit.plate), kit_dir / "plate.stl", false);
  write_stl(as_mold(kit.spacer), kit_dir / "spacer.stl", false);
  write_kit_3mf(kit_dir / "kit.3mf", kit);
  write_assembly_png(kit_dir / "assembly.png", kit, machine, title);
}

}  // namespace thermoform::sim
