#pragma once
// A sparse LDL^T of the sheet's Newton systems in 3 x 3 blocks, one per
// vertex: L is block unit lower triangular and D block diagonal with positive
// definite 3 x 3 blocks. The algorithm is PositiveLdlt's up-looking one with
// a vertex where that has a scalar row, so the pattern walks, the index loads
// and the scattered updates are a ninth of the scalar ones and each update is
// a fixed-size 3 x 3 product (docs/notes/block-factorisation.md). Its
// round-off differs from the scalar factors'; the paper's membrane keeps those.
//
// Fails at the first diagonal block that is not positive definite (Cholesky
// of the 3 x 3 block), as PositiveLdlt does at its first non-positive pivot.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <atomic>
#include <chrono>
#include <limits>
#include <vector>

#include "thermoform/sim/simulation_settings.hpp"

#include "solver/tree_split.hpp"

namespace thermoform::sim {

class BlockLdlt {
 public:
  using Matrix = Eigen::SparseMatrix<double>;
  /// The fill-reducing orders analyze() chooses between.
  enum class Ordering { minimum_degree, nested_dissection };
  /// How a column's updates of the rows below it are computed (BlockKernel; the fastest this
  /// processor runs by default). The kernels' round-off differs; the thread count changes neither's.
  /// Throws std::invalid_argument for a kernel this processor cannot run.
  void set_kernel(BlockKernel kernel);
  [[nodiscard]] BlockKernel kernel() const { return kernel_; }

  /// Symbolic analysis of `a` (n x n, n a multiple of 3, rows 3v..3v+2 one
  /// vertex's; its lower triangle is read): a fill-reducing order of the
  /// vertices (AMD on the vertex graph, or METIS's nested dissection where
  /// AMD's is expensive and it needs fewer flops), the elimination tree, the pattern of
  /// L and the split of the tree into two subtree groups and the rows above
  /// them, whose shares each group computes (docs/notes/block-factorisation.md).
  /// The split does not depend on `threads` (1 or 2): that only decides whether
  /// the groups run at once, so the factors are the same. Matrices with less
  /// work than `parallel_min_work` (flops, about) are not split.
  void analyze(const Matrix& a, int threads, double parallel_min_work = 2e6);

  /// Numeric factorisation of `a`, whose pattern must be the analysed one's.
  /// True when every diagonal block of D is positive definite; false as soon
  /// as one is not (or is not finite), and then the factors must not be used.
  bool factorize_positive(const Matrix& a);

  /// x = A^-1 b with the last successful factorisation. On a split factor the
  /// two groups' parts of the triangular solves run on the two threads that
  /// factorised them; the sums are the same on one.
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const;

  [[nodiscard]] Eigen::Index rows() const { return 3 * static_cast<Eigen::Index>(blocks_); }
  /// Off-diagonal 3 x 3 blocks of L.
  [[nodiscard]] std::size_t factor_blocks() const { return row_index_.size(); }
  /// Whether factorize_positive runs on two threads for this pattern.
  [[nodiscard]] bool parallel() const { return threads_ >= 2 && split_.parallel(); }
  /// The vertices in elimination order (the fill-reducing order).
  [[nodiscard]] const std::vector<int>& elimination_order() const { return order_; }
  /// The order analyze() chose.
  [[nodiscard]] Ordering ordering() const { return ordering_; }
  /// Floating-point operations of one complete factorisation: 54 per 3 x 3
  /// block product (27 multiply-adds). A column's m-th entry takes m + 2 of
  /// them (its updates of the m rows below, L_ki, D's update), so a column of c
  /// blocks takes c (c + 3) / 2. D's inversions are not counted.
  [[nodiscard]] double factorization_flops() const { return flops_; }
  /// Diagonal blocks computed by the last factorize_positive (all on success).
  [[nodiscard]] int pivots_computed() const { return pivots_computed_; }

 private:
  // solve() with the kernel's column operations (block_ldlt.cpp).
  template <class Columns>
  void solve_by_columns(const Eigen::VectorXd& b, Eigen::VectorXd& x) const;
  struct Workspace {
    std::vector<double> y;  // 9 per block row: the row of L being computed, times D
    std::vector<int> pattern;
    std::vector<int> tags;
  };
  bool factorize_rows(const double* values, const std::vector<int>* rows, Workspace& ws,
                      const std::atomic<bool>* stop, int& computed);
  void analyze_top_rows();
  // Adds A's row k (only its columns of `owner` when restricted) into ws.y and
  // puts row k's pattern over those columns, in topological order, in
  // ws.pattern[returned..blocks_) (none for the top rows: they use top_pattern_).
  template <bool restricted>
  int scatter_row(int k, const double* values, Workspace& ws, char owner) const;
  // Column i's step of row k's triangular solve: L_ki from y_i, the updates of
  // y over column i's entries so far and of d, L_ki appended to column i.
  void eliminate_column(int k, int i, double* y, Eigen::Matrix3d& d);
  // A group's columns' part of every top row (into shares_[group]), after the group's own rows.
  void share_top_rows(int group, const double* values, Workspace& ws, const std::atomic<bool>* stop);
  // The top rows: the two shares, A's entries over the top columns and the
  // solve over them. Each of the `parts` (1 or 2 threads) takes the next row
  // not taken, one row behind or ahead of the other (top_progress_).
  bool finish_top_rows(int part, int parts, const double* values, Workspace& ws,
                       const std::atomic<bool>* stop, int& computed);
  // Waits until top row t - 1 has appended to column `column` all it will
  // (false when `stop` is set first). A wait of more than kTopRowWait means the
  // other thread is not running: then part 1 takes no more rows.
  bool wait_for_column(std::size_t t, int column, const std::atomic<bool>* stop);

  static constexpr char kTop = 2;
  // AMD's flops (sum of squared block column counts) above which nested dissection is tried.
  static constexpr double kNestedDissectionMinFlops = 1e7;
  // A wait for the other top row that long means its thread is not running (a row's column
  // step takes well under a microsecond to tens of microseconds).
  static constexpr std::chrono::microseconds kTopRowWait{50};
  // A top row's progress once it is done: past every column.
  static constexpr int kTopRowDone = std::numeric_limits<int>::max();

  int blocks_ = 0;
  Ordering ordering_ = Ordering::minimum_degree;
  std::vector<int> order_;         // order_[k]: the vertex block eliminated k-th
  std::vector<int> parent_;        // elimination tree over eliminated positions
  std::vector<int> column_start_;  // per column of L, its first block
  std::vector<int> column_count_;  // per column, blocks filled so far (up-looking)
  std::vector<int> row_index_;     // per block of L, its row
  std::vector<double> lx_;         // per block of L, 9 values column-major
  std::vector<double> d_inverse_;  // per column, D^-1 (9 values)
  // Per eliminated position k, the blocks of A's row k left of and at the diagonal (in
  // eliminated positions): their column and the 9 value indices into a.valuePtr(), column-major
  // over the block as it appears in row k (transposed where only its mirror is stored).
  std::vector<int> gather_start_;
  std::vector<int> gather_column_;
  std::vector<int> gather_slots_;
  TreeSplit split_;
  int threads_ = 1;
  // With a split: per row its group (0, 1) or kTop; per top row t its pattern over the top columns
  // (top_pattern_start_[t]..), and where its share (those blocks and the diagonal) starts in shares_.
  std::vector<char> owner_;
  std::vector<int> top_pattern_start_;
  std::vector<int> top_pattern_;
  std::vector<int> share_start_;
  std::vector<double> shares_[2];
  // Per top row, the smallest column it may still append to (kTopRowDone once D_k^-1 is
  // written too and the row before it is done; -1 before it starts).
  std::vector<std::atomic<int>> top_progress_;
  std::atomic<std::size_t> next_top_row_{0};  // the next top row a part may take
  std::atomic<bool> top_alone_{false};        // part 0 takes the remaining top rows alone
  std::vector<int> top_index_;                // per row, its index in split_.top_rows (-1: a group's)
  // Per group column, its entries in its own group's rows: they come first, the top rows' after.
  std::vector<int> group_entries_;
  Workspace workspace_[2];
  int pivots_computed_ = 0;
  double flops_ = 0.0;
  BlockKernel kernel_ = fastest_block_kernel();
};

}  // namespace thermoform::sim
