#include "render/offscreen_renderer.hpp"

// OSMesa's header pulls in GL/gl.h; this translation unit is the only one that sees OpenGL.
#include <GL/osmesa.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>

namespace thermoform::sim {

Eigen::Vector3d RgbImage::at(int x, int y) const
{
  const std::size_t i = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + x);
  return Eigen::Vector3d(rgb[i], rgb[i + 1], rgb[i + 2]) / 255.0;
}

std::vector<View> standard_views()
{
  return {{"top", 0.0, 90.0}, {"front left", -35.0, 35.0}, {"back right", 145.0, 35.0}};
}

namespace {

/// Area-weighted vertex normals.
std::vector<Eigen::Vector3f> vertex_normals(const RenderMesh& mesh)
{
  std::vector<Eigen::Vector3f> normals(static_cast<std::size_t>(mesh.vertices_mm.rows()),
                                       Eigen::Vector3f::Zero());
  for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
    const Eigen::Vector3d a = mesh.vertices_mm.row(mesh.triangles(t, 0)).transpose();
    const Eigen::Vector3d b = mesh.vertices_mm.row(mesh.triangles(t, 1)).transpose();
    const Eigen::Vector3d c = mesh.vertices_mm.row(mesh.triangles(t, 2)).transpose();
    const Eigen::Vector3f n = (b - a).cross(c - a).cast<float>();
    for (int k = 0; k < 3; ++k) {
      normals[static_cast<std::size_t>(mesh.triangles(t, k))] += n;
    }
  }
  for (Eigen::Vector3f& n : normals) {
    n = n.squaredNorm() > 0 ? n.normalized() : Eigen::Vector3f::UnitZ();
  }
  return normals;
}

// OSMesa binds one context per thread; the daemon's planner and a test may render at once.
std::mutex& osmesa_mutex()
{
  static std::mutex m;
  return m;
}

}  // namespace

std::vector<std::vector<RgbImage>> render_scenes(const std::vector<std::vector<RenderMesh>>& scenes,
                                                 const std::vector<View>& views,
                                                 const Eigen::Vector3d& low_mm,
                                                 const Eigen::Vector3d& high_mm, int size_px,
                                                 const Eigen::Vector3d& background, double* px_per_mm)
{
  const std::lock_guard lock(osmesa_mutex());
  std::vector<std::uint8_t> buffer(static_cast<std::size_t>(size_px) * size_px * 4);
  OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (ctx == nullptr) {
    throw std::runtime_error("preview: cannot create an OSMesa (off-screen OpenGL) context");
  }
  struct Release {
    OSMesaContext ctx;
    ~Release() { OSMesaDestroyContext(ctx); }
  } release{ctx};
  if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, size_px, size_px)) {
    throw std::runtime_error(fmt::format("preview: cannot bind a {0} x {0} OSMesa buffer", size_px));
  }
  const Eigen::Vector3d centre = 0.5 * (low_mm + high_mm);
  const double radius = std::max(0.5 * (high_mm - low_mm).norm(), 1e-3) * 1.02;
  if (px_per_mm != nullptr) {
    *px_per_mm = size_px / (2.0 * radius);
  }

  std::vector<std::vector<RgbImage>> result;
  for (const std::vector<RenderMesh>& meshes : scenes) {
    // Textures once for all views.
    std::vector<GLuint> textures(meshes.size(), 0);
    std::vector<std::vector<Eigen::Vector3f>> normals;
    for (std::size_t m = 0; m < meshes.size(); ++m) {
      normals.push_back(vertex_normals(meshes[m]));
      const RgbImage* tex = meshes[m].texture;
      if (tex == nullptr || meshes[m].uv.rows() != meshes[m].vertices_mm.rows()) {
        continue;
      }
      glGenTextures(1, &textures[m]);
      glBindTexture(GL_TEXTURE_2D, textures[m]);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
      // Row 0 of the image is uploaded first, so t = 0 is its top row, as the UVs say.
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, tex->width, tex->height, 0, GL_RGB, GL_UNSIGNED_BYTE,
                   tex->rgb.data());
    }

    std::vector<RgbImage> images;
    for (const View& view : views) {
      glViewport(0, 0, size_px, size_px);
      glClearColor(static_cast<float>(background.x()), static_cast<float>(background.y()),
                   static_cast<float>(background.z()), 1.0f);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      glEnable(GL_DEPTH_TEST);
      glMatrixMode(GL_PROJECTION);
      glLoadIdentity();
      glOrtho(-radius, radius, -radius, radius, -2 * radius, 2 * radius);
      glMatrixMode(GL_MODELVIEW);
      glLoadIdentity();
      // Light from the viewer's upper left, fixed in eye space.
      const GLfloat light_dir[] = {-0.35f, 0.45f, 1.0f, 0.0f};
      const GLfloat diffuse[] = {0.75f, 0.75f, 0.75f, 1.0f};
      const GLfloat ambient[] = {0.35f, 0.35f, 0.35f, 1.0f};
      glLightfv(GL_LIGHT0, GL_POSITION, light_dir);
      glLightfv(GL_LIGHT0, GL_DIFFUSE, diffuse);
      glLightfv(GL_LIGHT0, GL_AMBIENT, ambient);
      const GLfloat no_ambient[] = {0.0f, 0.0f, 0.0f, 1.0f};
      glLightModelfv(GL_LIGHT_MODEL_AMBIENT, no_ambient);
      glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
      glEnable(GL_LIGHTING);
      glEnable(GL_LIGHT0);
      glEnable(GL_NORMALIZE);
      glEnable(GL_COLOR_MATERIAL);
      glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
      glRotated(-(90.0 - view.elevation_deg), 1, 0, 0);
      glRotated(-view.azimuth_deg, 0, 0, 1);
      glTranslated(-centre.x(), -centre.y(), -centre.z());

      for (std::size_t m = 0; m < meshes.size(); ++m) {
        const RenderMesh& mesh = meshes[m];
        const bool textured = textures[m] != 0;
        if (textured) {
          glEnable(GL_TEXTURE_2D);
          glBindTexture(GL_TEXTURE_2D, textures[m]);
          glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
        } else {
          glDisable(GL_TEXTURE_2D);
        }
        const bool colored = mesh.vertex_rgb.size() == static_cast<std::size_t>(mesh.vertices_mm.rows());
        glBegin(GL_TRIANGLES);
        for (Eigen::Index t = 0; t < mesh.triangles.rows(); ++t) {
          for (int k = 0; k < 3; ++k) {
            const int v = mesh.triangles(t, k);
            const auto vi = static_cast<std::size_t>(v);
            const Eigen::Vector3f c = colored ? mesh.vertex_rgb[vi] : Eigen::Vector3f::Ones();
            glColor3f(c.x(), c.y(), c.z());
            glNormal3f(normals[m][vi].x(), normals[m][vi].y(), normals[m][vi].z());
            if (textured) {
              glTexCoord2d(mesh.uv(v, 0), mesh.uv(v, 1));
            }
            glVertex3d(mesh.vertices_mm(v, 0), mesh.vertices_mm(v, 1), mesh.vertices_mm(v, 2));
          }
        }
        glEnd();
      }
      glFinish();
      RgbImage image;
      image.width = image.height = size_px;
      image.rgb.resize(static_cast<std::size_t>(size_px) * size_px * 3);
      // GL's row 0 is the bottom one.
      for (int y = 0; y < size_px; ++y) {
        const std::uint8_t* src = buffer.data() + static_cast<std::size_t>(size_px - 1 - y) * size_px * 4;
        std::uint8_t* dst = image.rgb.data() + static_cast<std::size_t>(y) * size_px * 3;
        for (int x = 0; x < size_px; ++x) {
          std::copy_n(src + 4 * x, 3, dst + 3 * x);
        }
      }
      images.push_back(std::move(image));
    }
    for (GLuint t : textures) {
      if (t != 0) {
        glDeleteTextures(1, &t);
      }
    }
    result.push_back(std::move(images));
  }
  return result;
}

}  // namespace thermoform::sim
