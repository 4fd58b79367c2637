#include "thermoform/web/files.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <array>
#include <fstream>
#include <stdexcept>

namespace thermoform::web {

namespace fs = std::filesystem;

StaticFiles::StaticFiles(const fs::path& page_dir, const fs::path& three_dir)
{
  if (!fs::is_regular_file(page_dir / "index.html")) {
    throw std::runtime_error(fmt::format("{}: no index.html (--page-dir)", page_dir.string()));
  }
  for (const auto& entry : fs::recursive_directory_iterator(page_dir)) {
    if (entry.is_regular_file()) {
      files_["/" + fs::relative(entry.path(), page_dir).generic_string()] = entry.path();
    }
  }
  files_["/"] = page_dir / "index.html";
  // Only the three files the page imports; their relative imports ("../../../build/three.module.js")
  // resolve inside the same table.
  static constexpr std::array three_files = {"build/three.module.js", "examples/jsm/loaders/GLTFLoader.js",
                                             "examples/jsm/controls/OrbitControls.js"};
  if (!three_dir.empty()) {
    has_three_ = true;
    for (const char* file : three_files) {
      if (fs::is_regular_file(three_dir / file)) {
        files_[std::string("/three/") + file] = three_dir / file;
      } else {
        has_three_ = false;
      }
    }
  }
}

const fs::path* StaticFiles::find(std::string_view url_path) const
{
  const auto it = files_.find(url_path);
  return it == files_.end() ? nullptr : &it->second;
}

std::string_view content_type(const fs::path& file)
{
  static const std::map<std::string, std::string_view, std::less<>> types = {
      {".html", "text/html; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".json", "application/json"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".jpeg", "image/jpeg"},
      {".svg", "image/svg+xml"},
      {".pdf", "application/pdf"},
      {".stl", "model/stl"},
      {".ply", "application/octet-stream"},
      {".3mf", "model/3mf"},
      {".glb", "model/gltf-binary"},
      {".tiff", "image/tiff"},
      {".csv", "text/csv; charset=utf-8"},
      {".wav", "audio/wav"},
  };
  const auto it = types.find(file.extension().string());
  return it == types.end() ? std::string_view("application/octet-stream") : it->second;
}

std::optional<fs::path> job_output_file(const nlohmann::json& job_record, std::string_view key)
{
  if (!job_record.is_object() || !job_record.contains("outputs") || !job_record["outputs"].is_object()) {
    return std::nullopt;
  }
  const auto& outputs = job_record["outputs"];
  const auto it = outputs.find(std::string(key));
  if (it == outputs.end() || !it->is_string()) {
    return std::nullopt;
  }
  fs::path file(it->get<std::string>());
  std::error_code ec;
  if (!file.is_absolute() || !fs::is_regular_file(file, ec)) {
    return std::nullopt;
  }
  return file;
}

std::optional<std::string> upload_name_problem(std::string_view name)
{
  if (name.empty() || name.size() > 96) {
    return "the file name must be 1 to 96 characters";
  }
  if (name.front() == '.') {
    return "the file name must not start with '.'";
  }
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) {
      return fmt::format("the file name \"{}\" may hold only letters, digits, '.', '_' and '-'", name);
    }
  }
  // Self-contained model files only: a .gltf needs its .bin and images beside it, a single upload cannot.
  static constexpr std::array extensions = {".stl", ".obj", ".ply", ".off",  ".glb",
                                            ".3mf", ".png", ".jpg", ".jpeg", ".json"};
  std::string lower(name);
  for (auto& c : lower) {
    c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  }
  for (std::string_view ext : extensions) {
    if (lower.size() > ext.size() && lower.ends_with(ext)) {
      return std::nullopt;
    }
  }
  return fmt::format(
      "\"{}\": not a model, texture or job file (.stl .obj .ply .off .glb .3mf .png .jpg .json)", name);
}

bool is_plain_word(std::string_view s) noexcept
{
  if (s.empty() || s.size() > 64) {
    return false;
  }
  for (const char c : s) {
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '-')) {
      return false;
    }
  }
  return true;
}

std::optional<std::string_view> query_value(std::string_view target, std::string_view key)
{
  const auto q = target.find('?');
  if (q == std::string_view::npos) {
    return std::nullopt;
  }
  auto query = target.substr(q + 1);
  while (!query.empty()) {
    const auto end = query.find('&');
    const auto pair = query.substr(0, end);
    const auto eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == key) {
      return pair.substr(eq + 1);
    }
    if (end == std::string_view::npos) {
      break;
    }
    query.remove_prefix(end + 1);
  }
  return std::nullopt;
}

void write_file_atomically(const fs::path& dir, const std::string& name, std::string_view bytes)
{
  const auto final_path = dir / name;
  const auto temporary = dir / fmt::format(".tmp-{}-{}", ::getpid(), name);
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw std::runtime_error(fmt::format("{}: cannot write the upload", final_path.string()));
    }
  }
  std::error_code ec;
  fs::rename(temporary, final_path, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw std::runtime_error(fmt::format("{}: cannot move the upload into place", final_path.string()));
  }
}

}  // namespace thermoform::web
