#pragma once
// Shared by the libFuzzer targets: the contract every parser is held to.
//
// A parser may return a value or throw its documented, typed error (InputError, JsonError,
// RpcError). Anything else (another exception type, a crash, a sanitizer report, a hang, an
// allocation past -rss_limit_mb / -malloc_limit_mb) is a finding: the target aborts so libFuzzer
// keeps the input as crash-<sha1> (docs/fuzzing.md).

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace thermoform::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size)
{
  return {reinterpret_cast<const char*>(data), size};
}

/// Aborts with the reason: an input that breaks the contract.
[[noreturn]] inline void contract_broken(const char* what, const char* detail)
{
  std::fprintf(stderr, "fuzz contract broken: %s: %s\n", what, detail);
  std::abort();
}

/// Runs `parse`; the typed error `Expected` (and its subclasses) is a clean rejection, any other
/// exception breaks the contract. A one-line message is part of the contract too.
template <class... Expected, class Parse>
void expect_clean(Parse&& parse)
{
  try {
    parse();
  } catch (const std::exception& e) {
    const bool typed = (... || (dynamic_cast<const Expected*>(&e) != nullptr));
    if (!typed) {
      contract_broken("untyped exception", e.what());
    }
    if (std::string_view(e.what()).empty()) {
      contract_broken("empty error message", "");
    }
  }
}

/// A scratch file per process whose name ends in `extension` (the mesh and texture loaders read
/// files, and pick the format by extension), rewritten for every input.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& extension)
      : dir_(std::filesystem::temp_directory_path() / ("thermoform-fuzz-" + std::to_string(::getpid()))),
        path_(dir_ / ("input" + extension))
  {
    std::filesystem::create_directories(dir_);
  }
  ~ScratchFile()
  {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;

  /// Writes the input and returns the file's path.
  const std::filesystem::path& write(const std::uint8_t* data, std::size_t size)
  {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    return path_;
  }
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  std::filesystem::path path_;
};

}  // namespace thermoform::fuzz
