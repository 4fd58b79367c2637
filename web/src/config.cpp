#include "thermoform/web/config.hpp"

#include "thermoform/base/strict_json.hpp"

namespace thermoform::web {

void read_web_config(const std::filesystem::path& file, WebSettings& settings)
{
  const auto document = base::read_json_file(file);
  base::ObjectReader r(document, file.string());
  const auto base_dir = std::filesystem::absolute(file).parent_path();
  auto path = [&](std::string_view key, std::string& out) {
    if (auto value = r.optional_string(key)) {
      out = value->empty() ? std::string() : (base_dir / *value).lexically_normal().string();
    }
  };
  path("socket", settings.socket);
  settings.listen = r.string_or("listen", settings.listen);
  path("token_file", settings.token_file);
  path("page_dir", settings.page_dir);
  path("three_dir", settings.three_dir);
  path("upload_dir", settings.upload_dir);
  settings.max_upload_mib =
      r.number_or("max_upload_mib", settings.max_upload_mib, {min_upload_mib, max_upload_mib});
  settings.max_client_queue_kib = r.integer_or("max_client_queue_kib", settings.max_client_queue_kib,
                                               {min_client_queue_kib, max_client_queue_kib});
  if (auto origins = r.optional_strings("allow_origin")) {
    settings.allow_origin = *origins;
  }
  settings.keep_uploads_hours =
      r.number_or("keep_uploads_hours", settings.keep_uploads_hours, {0.0, max_keep_uploads_hours});
  r.finish();
}

}  // namespace thermoform::web
