#pragma once
// The header of the Markdown tables bench prints: the column names and, derived from them, the rule
// row with each column's alignment, so that the two never disagree in count.

#include <string>
#include <vector>

namespace thermoform::sim {

enum class ColumnAlign { left, centre, right };

struct TableColumn {
  std::string name;
  ColumnAlign align = ColumnAlign::right;  // numbers
};

/// "| a | b |\n|---|---:|\n" for the columns in order.
inline std::string markdown_table_header(const std::vector<TableColumn>& columns)
{
  std::string names = "|";
  std::string rule = "|";
  for (const TableColumn& column : columns) {
    names += " " + column.name + " |";
    rule += column.align == ColumnAlign::left     ? "---|"
            : column.align == ColumnAlign::centre ? ":---:|"
                                                  : "---:|";
  }
  return names + "\n" + rule + "\n";
}

}  // namespace thermoform::sim
