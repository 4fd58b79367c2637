#include "output/output_file.hpp"

#include <fmt/format.h>

#include <fstream>
#include <stdexcept>
#include <system_error>

namespace thermoform::sim::detail {

PendingFile::PendingFile(std::filesystem::path target) : target_(std::move(target))
{
  temp_ = target_;
  temp_ += ".tmp";
}

PendingFile::~PendingFile()
{
  if (!committed_) {
    std::error_code ignored;
    std::filesystem::remove(temp_, ignored);
  }
}

void PendingFile::commit()
{
  std::error_code error;
  std::filesystem::rename(temp_, target_, error);
  if (error) {
    throw std::runtime_error(fmt::format("{}: cannot write ({})", target_.string(), error.message()));
  }
  committed_ = true;
}

void write_text_file(const std::filesystem::path& path, const std::string& content)
{
  PendingFile pending(path);
  {
    std::ofstream out(pending.temp_path(), std::ios::binary);
    out << content;
    out.close();
    if (!out) {
      throw std::runtime_error(fmt::format("{}: cannot write", path.string()));
    }
  }
  pending.commit();
}

}  // namespace thermoform::sim::detail
