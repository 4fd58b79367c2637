#pragma once
// The pattern's files for the printers: an RGB preview PNG, one CMYK TIFF per
// pass and a 1:1 PDF on A4 decal film (Sec. 6.1).

#include <string>
#include <vector>

#include "pattern/pattern.hpp"

namespace thermoform::sim {

/// Writes pass `pass` (1-based) of `pattern` as an 8-bit RGB PNG (blank is
/// white) with its physical size in the pHYs chunk. Throws std::runtime_error
/// naming the path if it cannot be written.
void write_pattern_png(const std::string& path, const Pattern& pattern, int pass = 1);

/// Writes `dir`/pattern_pass_N.tiff for N = 1 .. pattern.passes: 8-bit CMYK
/// (separated, ink set CMYK), resolution tags in dpi. Returns the paths.
std::vector<std::string> write_pattern_tiffs(const std::string& dir, const Pattern& pattern);

/// Removes `dir`/pattern_pass_N.tiff for every N > `passes` (N a positive
/// decimal without leading zeros; no other file is touched), so a folder that
/// held a run with more passes does not mix runs. Returns the removed paths.
/// Throws InputError naming the file when one cannot be removed.
std::vector<std::string> remove_stale_pass_tiffs(const std::string& dir, int passes);

/// Writes a PDF with one A4 page per pass: the pass at exact physical size,
/// centred, crop marks at the corners of the pattern (the clip's inner
/// boundary) and a registration mark below it. `title` is printed in the margin.
void write_pattern_pdf(const std::string& path, const Pattern& pattern, const std::string& title);

/// A4 page size in PDF points.
inline constexpr double kA4WidthPt = 595.2756;
inline constexpr double kA4HeightPt = 841.8898;

}  // namespace thermoform::sim
