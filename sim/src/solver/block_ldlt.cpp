#include "solver/block_ldlt.hpp"

#include <metis.h>

#include <Eigen/OrderingMethods>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "parallel/parallel_for.hpp"
#include "solver/sparse_slot.hpp"

namespace thermoform::sim {

namespace {

using Block = Eigen::Matrix3d;
using BlockMap = Eigen::Map<Eigen::Matrix3d>;
using ConstBlockMap = Eigen::Map<const Eigen::Matrix3d>;

// D^-1 of a symmetric 3 x 3 block (its lower triangle read) by Cholesky;
// false when the block is not positive definite or not finite.
bool invert_positive(const Block& d, double* inverse)
{
  const double a00 = d(0, 0);
  if (!(a00 > 0.0)) {
    return false;
  }
  const double c00 = std::sqrt(a00);
  const double c10 = d(1, 0) / c00;
  const double c20 = d(2, 0) / c00;
  const double a11 = d(1, 1) - c10 * c10;
  if (!(a11 > 0.0)) {
    return false;
  }
  const double c11 = std::sqrt(a11);
  const double c21 = (d(2, 1) - c20 * c10) / c11;
  const double a22 = d(2, 2) - c20 * c20 - c21 * c21;
  if (!(a22 > 0.0)) {
    return false;
  }
  const double c22 = std::sqrt(a22);
  // C^-1 (lower triangular), then D^-1 = C^-T C^-1.
  const double i00 = 1.0 / c00;
  const double i11 = 1.0 / c11;
  const double i22 = 1.0 / c22;
  const double i10 = -c10 * i00 * i11;
  const double i21 = -c21 * i11 * i22;
  const double i20 = -(c20 * i00 + c21 * i10) * i22;
  BlockMap out(inverse);
  out(0, 0) = i00 * i00 + i10 * i10 + i20 * i20;
  out(1, 1) = i11 * i11 + i21 * i21;
  out(2, 2) = i22 * i22;
  out(1, 0) = out(0, 1) = i10 * i11 + i20 * i21;
  out(2, 0) = out(0, 2) = i20 * i22;
  out(2, 1) = out(1, 2) = i21 * i22;
  return out.allFinite();
}

// The vertex graph of a's lower triangle, both triangles, rows sorted: vertex a couples to vertex b
// where a block (a, b) holds an entry, and to itself where its diagonal does. Built in two passes
// over per-vertex lists: triplets would carry each of a block's nine entries twice and sort them
// all (a third of an analysis at 40k triangles).
Eigen::SparseMatrix<double> vertex_graph(const Eigen::SparseMatrix<double>& a, int nb)
{
  // below[b]: the vertices a >= b coupled to b, from b's three columns.
  std::vector<int> below_start(static_cast<std::size_t>(nb) + 1, 0);
  std::vector<int> below;
  below.reserve(static_cast<std::size_t>(a.nonZeros() / 6 + nb));
  std::vector<int> seen(static_cast<std::size_t>(nb), -1);
  for (int cb = 0; cb < nb; ++cb) {
    const auto begin = static_cast<std::ptrdiff_t>(below.size());
    for (int col = 3 * cb; col < 3 * cb + 3 && col < a.outerSize(); ++col) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(a, col); it; ++it) {
        const int rb = static_cast<int>(it.row()) / 3;
        if (it.row() >= col && (rb != cb || it.row() == col) && seen[static_cast<std::size_t>(rb)] != cb) {
          seen[static_cast<std::size_t>(rb)] = cb;
          below.push_back(rb);
        }
      }
    }
    std::sort(below.begin() + begin, below.end());
    below_start[static_cast<std::size_t>(cb) + 1] = static_cast<int>(below.size());
  }
  // Column c holds the vertices b < c that list it (in increasing b), then its own list.
  std::vector<int> outer(static_cast<std::size_t>(nb) + 1, 0);
  for (int cb = 0; cb < nb; ++cb) {
    for (int k = below_start[static_cast<std::size_t>(cb)]; k < below_start[static_cast<std::size_t>(cb) + 1];
         ++k) {
      const int rb = below[static_cast<std::size_t>(k)];
      ++outer[static_cast<std::size_t>(cb) + 1];
      if (rb != cb) {
        ++outer[static_cast<std::size_t>(rb) + 1];
      }
    }
  }
  for (int c = 0; c < nb; ++c) {
    outer[static_cast<std::size_t>(c) + 1] += outer[static_cast<std::size_t>(c)];
  }
  std::vector<int> inner(static_cast<std::size_t>(outer.back()));
  std::vector<int> next(outer.begin(), outer.end() - 1);
  for (int cb = 0; cb < nb; ++cb) {
    for (int k = below_start[static_cast<std::size_t>(cb)]; k < below_start[static_cast<std::size_t>(cb) + 1];
         ++k) {
      const int rb = below[static_cast<std::size_t>(k)];
      inner[static_cast<std::size_t>(next[static_cast<std::size_t>(cb)]++)] = rb;
      if (rb != cb) {
        inner[static_cast<std::size_t>(next[static_cast<std::size_t>(rb)]++)] = cb;
      }
    }
  }
  Eigen::SparseMatrix<double> graph;
  set_pattern(graph, nb, nb, outer, inner, 1.0);
  return graph;
}

// AMD on the vertex graph (both triangles): order[k] is the vertex eliminated k-th.
std::vector<int> minimum_degree_order(const Eigen::SparseMatrix<double>& graph)
{
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> inverse_order;
  Eigen::AMDOrdering<int>()(graph, inverse_order);
  return {inverse_order.indices().data(), inverse_order.indices().data() + graph.rows()};
}

// METIS's multilevel nested dissection of the vertex graph, as above.
std::vector<int> nested_dissection_order(const Eigen::SparseMatrix<double>& graph)
{
  const auto nb = static_cast<idx_t>(graph.rows());
  std::vector<idx_t> offsets(1, 0);
  std::vector<idx_t> neighbours;
  neighbours.reserve(static_cast<std::size_t>(graph.nonZeros()));
  for (idx_t v = 0; v < nb; ++v) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(graph, v); it; ++it) {
      if (it.row() != v) {
        neighbours.push_back(static_cast<idx_t>(it.row()));
      }
    }
    offsets.push_back(static_cast<idx_t>(neighbours.size()));
  }
  std::vector<idx_t> order(static_cast<std::size_t>(nb));
  std::vector<idx_t> position(static_cast<std::size_t>(nb));
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  // Separators may leave the halves 1.5:1 (NodeND's default is 1.2:1): on the sheet's
  // grid graphs that gives 8-11 % fewer factor entries and 15-25 % faster
  // factorisations from 20k to 60k triangles (docs/notes/block-factorisation.md).
  options[METIS_OPTION_UFACTOR] = 500;
  idx_t count = nb;
  if (nb == 0 || METIS_NodeND(&count, offsets.data(), neighbours.data(), nullptr, options, order.data(),
                              position.data()) != METIS_OK) {
    return {};  // no order: the caller keeps AMD's
  }
  return {order.begin(), order.end()};
}

struct EliminationTree {
  std::vector<int> position;                               // per vertex, where it is eliminated
  std::vector<int> parent;                                 // over eliminated positions, -1 at a root
  std::vector<int> counts;                                 // blocks below the diagonal per column of L
  double flops = std::numeric_limits<double>::infinity();  // sum of squared column counts, about
  double factorization_flops = 0.0;                        // exactly, as BlockLdlt::factorization_flops
};

// Liu's up-looking walk for the elimination tree and L's column counts of the
// vertex graph eliminated in `order` (empty: no tree, infinite flops).
EliminationTree elimination_tree(const Eigen::SparseMatrix<double>& graph, const std::vector<int>& order)
{
  EliminationTree tree;
  const auto nb = static_cast<int>(graph.rows());
  if (static_cast<int>(order.size()) != nb) {
    return tree;
  }
  std::vector<int>& position = tree.position;
  position.resize(static_cast<std::size_t>(nb));
  for (int k = 0; k < nb; ++k) {
    position[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])] = k;
  }
  tree.parent.assign(static_cast<std::size_t>(nb), -1);
  tree.counts.assign(static_cast<std::size_t>(nb), 0);
  std::vector<int> tags(static_cast<std::size_t>(nb), -1);
  for (int k = 0; k < nb; ++k) {
    tags[static_cast<std::size_t>(k)] = k;
    for (Eigen::SparseMatrix<double>::InnerIterator it(graph, order[static_cast<std::size_t>(k)]); it; ++it) {
      for (int i = position[static_cast<std::size_t>(it.row())];
           i < k && tags[static_cast<std::size_t>(i)] != k; i = tree.parent[static_cast<std::size_t>(i)]) {
        if (tree.parent[static_cast<std::size_t>(i)] < 0) {
          tree.parent[static_cast<std::size_t>(i)] = k;
        }
        ++tree.counts[static_cast<std::size_t>(i)];
        tags[static_cast<std::size_t>(i)] = k;
      }
    }
  }
  tree.flops = 0.0;
  for (const int c : tree.counts) {
    tree.flops += static_cast<double>(c) * c;
    tree.factorization_flops += 27.0 * c * (c + 3.0);  // 54 flops per block product, c (c + 3) / 2 products
  }
  return tree;
}

#if defined(__x86_64__)
// The fused kernel: a 3 x 3 block update Y -= W L^T (column-major blocks) with AVX2 and FMA. Entry
// a + 3b of Y gets W(a, c) L(b, c) for c = 0, 1, 2; entries 0..3 and 4..7 are one register each (W's
// part fixed over a column, L's permuted from a load), entry 8 is alone. The build's baseline x86-64
// has only SSE2, on which Eigen's 3 x 3 products take about three times the instructions
// (docs/notes/block-factorisation.md).
//
// The patterns of W(a, c) over the entries a + 3b, for c = 0, 1, 2: entries 0..3 and 4..7.
struct FusedFactor {
  __m256d low[3];
  __m256d high[3];
  const double* last;  // W(2, c) at last[3c]
};

[[gnu::target("avx2,fma")]] inline FusedFactor fused_factor(const double* w)
{
  FusedFactor f{};
  for (int c = 0; c < 3; ++c) {
    const double* col = w + 3 * c;
    f.low[c] = _mm256_setr_pd(col[0], col[1], col[2], col[0]);
    f.high[c] = _mm256_setr_pd(col[1], col[2], col[0], col[1]);
  }
  f.last = w + 2;
  return f;
}

// Y -= W L^T (or Y = W L^T when `assign`), Y(a, b) = sum_c W(a, c) L(b, c) in the order c = 0, 1, 2.
template <bool assign>
[[gnu::target("avx2,fma"), gnu::always_inline]] inline void fused_update(const FusedFactor& w,
                                                                         const double* l, double* y)
{
  const __m256d c0 = _mm256_loadu_pd(l);      // L(0..2, 0), L(0, 1)
  const __m256d c1 = _mm256_loadu_pd(l + 3);  // L(0..2, 1), L(0, 2)
  const __m256d c2 = _mm256_loadu_pd(l + 5);  // L(2, 1), L(0..2, 2): inside the block
  __m256d a;
  __m256d b;
  if constexpr (assign) {
    a = _mm256_mul_pd(w.low[0], _mm256_permute4x64_pd(c0, 0x40));   // 0, 0, 0, 1
    b = _mm256_mul_pd(w.high[0], _mm256_permute4x64_pd(c0, 0xA5));  // 1, 1, 2, 2
    a = _mm256_fmadd_pd(w.low[1], _mm256_permute4x64_pd(c1, 0x40), a);
    b = _mm256_fmadd_pd(w.high[1], _mm256_permute4x64_pd(c1, 0xA5), b);
    a = _mm256_fmadd_pd(w.low[2], _mm256_permute4x64_pd(c2, 0x95), a);   // 1, 1, 1, 2
    b = _mm256_fmadd_pd(w.high[2], _mm256_permute4x64_pd(c2, 0xFA), b);  // 2, 2, 3, 3
    y[8] = std::fma(w.last[6], l[8], std::fma(w.last[3], l[5], w.last[0] * l[2]));
  } else {
    a = _mm256_loadu_pd(y);
    b = _mm256_loadu_pd(y + 4);
    a = _mm256_fnmadd_pd(w.low[0], _mm256_permute4x64_pd(c0, 0x40), a);
    b = _mm256_fnmadd_pd(w.high[0], _mm256_permute4x64_pd(c0, 0xA5), b);
    a = _mm256_fnmadd_pd(w.low[1], _mm256_permute4x64_pd(c1, 0x40), a);
    b = _mm256_fnmadd_pd(w.high[1], _mm256_permute4x64_pd(c1, 0xA5), b);
    a = _mm256_fnmadd_pd(w.low[2], _mm256_permute4x64_pd(c2, 0x95), a);
    b = _mm256_fnmadd_pd(w.high[2], _mm256_permute4x64_pd(c2, 0xFA), b);
    y[8] = std::fma(-w.last[6], l[8], std::fma(-w.last[3], l[5], std::fma(-w.last[0], l[2], y[8])));
  }
  _mm256_storeu_pd(y, a);
  _mm256_storeu_pd(y + 4, b);
}

// eliminate_column's arithmetic with the fused kernel: w = Y_i (then cleared), L_ki = w D_i^-1
// into lx[end] (D_i^-1 is symmetric, so it is W L^T with L = D_i^-1), Y_r -= w L_p^T over the
// column's entries [begin, end), d -= L_ki w^T.
[[gnu::target("avx2,fma")]] void eliminate_column_fused(double* __restrict y, double* __restrict yi,
                                                        const double* __restrict d_inverse,
                                                        const int* __restrict rows, double* __restrict lx,
                                                        int begin, int end, double* __restrict d)
{
  double w[9];
  std::copy(yi, yi + 9, w);
  std::fill(yi, yi + 9, 0.0);
  const FusedFactor wf = fused_factor(w);
  double* l_ki = lx + 9 * static_cast<std::ptrdiff_t>(end);
  fused_update<true>(wf, d_inverse, l_ki);
  for (int p = begin; p < end; ++p) {
    fused_update<false>(wf, lx + 9 * static_cast<std::ptrdiff_t>(p),
                        y + 9 * static_cast<std::ptrdiff_t>(rows[p]));
  }
  fused_update<false>(fused_factor(l_ki), w, d);
}
#endif

}  // namespace

BlockKernel fastest_block_kernel()
{
  // The processor does not change while the program runs: ask it once.
  static const BlockKernel fastest = [] {
#if defined(__x86_64__)
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
      return BlockKernel::avx2_fma;
    }
#endif
    return BlockKernel::portable;
  }();
  return fastest;
}

void BlockLdlt::set_kernel(BlockKernel kernel)
{
  if (kernel == BlockKernel::avx2_fma && fastest_block_kernel() != BlockKernel::avx2_fma) {
    throw std::invalid_argument("BlockLdlt: this processor has no AVX2 and FMA");
  }
  kernel_ = kernel;
}

void BlockLdlt::analyze(const Matrix& a, int threads, double parallel_min_work)
{
  if (a.rows() != a.cols() || a.rows() % 3 != 0) {
    throw std::invalid_argument("BlockLdlt: the matrix must be square with 3 rows per vertex");
  }
  const int nb = static_cast<int>(a.rows() / 3);
  blocks_ = nb;
  const Matrix graph = vertex_graph(a, nb);
  // AMD's order, or METIS's nested dissection where that needs fewer flops. METIS costs about
  // as much as one factorisation (12 ms at 5k vertices), so it is tried only on systems whose AMD
  // factorisation is expensive (the 40k cone's, where it saves 10-35 %); the 10k cone's gain
  // 0-15 % on some of their systems and lose on others (docs/notes/block-factorisation.md).
  ordering_ = Ordering::minimum_degree;
  order_ = minimum_degree_order(graph);
  EliminationTree tree = elimination_tree(graph, order_);
  if (tree.flops > kNestedDissectionMinFlops) {
    std::vector<int> dissection = nested_dissection_order(graph);
    EliminationTree dissection_tree = elimination_tree(graph, dissection);
    if (dissection_tree.flops < tree.flops) {
      ordering_ = Ordering::nested_dissection;
      order_ = std::move(dissection);
      tree = std::move(dissection_tree);
    }
  }
  const std::vector<int>& position = tree.position;

  // Row k's blocks left of and at the diagonal, with the slots of their entries.
  gather_start_.assign(1, 0);
  gather_column_.clear();
  gather_slots_.clear();
  for (int k = 0; k < nb; ++k) {
    const int vk = order_[static_cast<std::size_t>(k)];
    for (Matrix::InnerIterator it(graph, vk); it; ++it) {
      const int vi = static_cast<int>(it.row());
      const int i = position[static_cast<std::size_t>(vi)];
      if (i > k) {
        continue;
      }
      gather_column_.push_back(i);
      for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) {
          // Entry (r, c) of block A(vk, vi), from the lower triangle.
          const int row = 3 * vk + r;
          const int col = 3 * vi + c;
          gather_slots_.push_back(slot_of(a, std::max(row, col), std::min(row, col)));
        }
      }
    }
    gather_start_.push_back(static_cast<int>(gather_column_.size()));
  }
  parent_ = std::move(tree.parent);
  const std::vector<int>& counts = tree.counts;
  column_start_.assign(static_cast<std::size_t>(nb) + 1, 0);
  for (int k = 0; k < nb; ++k) {
    column_start_[static_cast<std::size_t>(k) + 1] =
        column_start_[static_cast<std::size_t>(k)] + counts[static_cast<std::size_t>(k)];
  }
  flops_ = tree.factorization_flops;
  column_count_.assign(static_cast<std::size_t>(nb), 0);
  row_index_.assign(static_cast<std::size_t>(column_start_.back()), 0);
  lx_.assign(9 * row_index_.size(), 0.0);
  d_inverse_.assign(9 * static_cast<std::size_t>(nb), 0.0);
  for (Workspace& ws : workspace_) {
    ws.y.assign(9 * static_cast<std::size_t>(nb), 0.0);
    ws.pattern.resize(static_cast<std::size_t>(nb));
    ws.tags.resize(static_cast<std::size_t>(nb));
  }
  // The split is made whatever the thread count, so one thread and two do the same sums.
  threads_ = threads;
  std::vector<double> work(static_cast<std::size_t>(nb));
  for (int k = 0; k < nb; ++k) {
    const double scalar_count = 3.0 * counts[static_cast<std::size_t>(k)];
    work[static_cast<std::size_t>(k)] = scalar_count * scalar_count;
  }
  split_ = split_elimination_tree(parent_.data(), work, parallel_min_work);
  analyze_top_rows();
}

void BlockLdlt::analyze_top_rows()
{
  const int nb = blocks_;
  owner_.assign(static_cast<std::size_t>(nb), kTop);
  for (int g = 0; g < 2; ++g) {
    for (const int k : split_.group_rows[g]) {
      owner_[static_cast<std::size_t>(k)] = static_cast<char>(g);
    }
  }
  // Row k's pattern over the top columns (they are all ancestors of A's row k
  // entries, so a walk up the tree from each finds them), increasing.
  top_pattern_start_.assign(1, 0);
  top_pattern_.clear();
  share_start_.assign(1, 0);
  std::vector<int> tags(static_cast<std::size_t>(nb), -1);
  std::vector<int> row;
  for (const int k : split_.top_rows) {
    row.clear();
    tags[static_cast<std::size_t>(k)] = k;
    for (int e = gather_start_[static_cast<std::size_t>(k)];
         e < gather_start_[static_cast<std::size_t>(k) + 1]; ++e) {
      for (int i = gather_column_[static_cast<std::size_t>(e)]; tags[static_cast<std::size_t>(i)] != k;
           i = parent_[static_cast<std::size_t>(i)]) {
        tags[static_cast<std::size_t>(i)] = k;
        if (owner_[static_cast<std::size_t>(i)] == kTop) {
          row.push_back(i);
        }
      }
    }
    std::sort(row.begin(), row.end());
    top_pattern_.insert(top_pattern_.end(), row.begin(), row.end());
    top_pattern_start_.push_back(static_cast<int>(top_pattern_.size()));
    share_start_.push_back(share_start_.back() + static_cast<int>(row.size()) + 1);  // and the diagonal
  }
  for (std::vector<double>& share : shares_) {
    share.assign(9 * static_cast<std::size_t>(share_start_.back()), 0.0);
  }
  top_progress_ = std::vector<std::atomic<int>>(split_.top_rows.size());
  top_index_.assign(static_cast<std::size_t>(nb), -1);
  group_entries_.assign(static_cast<std::size_t>(nb), 0);
  for (std::size_t t = 0; t < split_.top_rows.size(); ++t) {
    top_index_[static_cast<std::size_t>(split_.top_rows[t])] = static_cast<int>(t);
  }
}

template <bool restricted>
int BlockLdlt::scatter_row(int k, const double* values, Workspace& ws, char owner) const
{
  const int nb = blocks_;
  double* __restrict y = ws.y.data();
  int* __restrict pattern = ws.pattern.data();
  int* __restrict tags = ws.tags.data();
  const int* __restrict parent = parent_.data();
  const char* __restrict owners = owner_.data();
  int top = nb;
  tags[k] = k;
  for (int e = gather_start_[static_cast<std::size_t>(k)]; e < gather_start_[static_cast<std::size_t>(k) + 1];
       ++e) {
    int i = gather_column_[static_cast<std::size_t>(e)];
    if (restricted && owners[i] != owner) {
      continue;
    }
    const int* slots = &gather_slots_[9 * static_cast<std::size_t>(e)];
    double* yi = y + 9 * static_cast<std::ptrdiff_t>(i);
    for (int q = 0; q < 9; ++q) {
      if (slots[q] >= 0) {
        yi[q] += values[slots[q]];
      }
    }
    if (restricted && owner == kTop) {
      continue;  // the top rows' pattern over the top columns is top_pattern_
    }
    int len = 0;
    for (; (!restricted || owners[i] == owner) && tags[i] != k; i = parent[i]) {
      pattern[len++] = i;
      tags[i] = k;
    }
    while (len > 0) {
      pattern[--top] = pattern[--len];
    }
  }
  return top;
}

// Inlined into the row loops, so that d stays in registers across a row.
[[gnu::always_inline]] inline void BlockLdlt::eliminate_column(int k, int i, double* __restrict y, Block& d)
{
  const int p_begin = column_start_[static_cast<std::size_t>(i)];
  const int p_end = p_begin + column_count_[static_cast<std::size_t>(i)];
#if defined(__x86_64__)
  if (kernel_ == BlockKernel::avx2_fma) {
    eliminate_column_fused(y, y + 9 * static_cast<std::ptrdiff_t>(i),
                           d_inverse_.data() + 9 * static_cast<std::ptrdiff_t>(i), row_index_.data(),
                           lx_.data(), p_begin, p_end, d.data());
  } else
#endif
  {
    BlockMap yi(y + 9 * static_cast<std::ptrdiff_t>(i));
    const Block w = yi;  // L_ki D_i
    yi.setZero();
    const Block l_ki = w * ConstBlockMap(d_inverse_.data() + 9 * static_cast<std::ptrdiff_t>(i));
    const int* __restrict li = row_index_.data();
    const double* __restrict lx = lx_.data();
    for (int p = p_begin; p < p_end; ++p) {
      BlockMap(y + 9 * static_cast<std::ptrdiff_t>(li[p])).noalias() -=
          w * ConstBlockMap(lx + 9 * static_cast<std::ptrdiff_t>(p)).transpose();
    }
    d.noalias() -= l_ki * w.transpose();
    BlockMap(lx_.data() + 9 * static_cast<std::ptrdiff_t>(p_end)) = l_ki;
  }
  // L_ki appended to column i.
  row_index_[static_cast<std::size_t>(p_end)] = k;
  ++column_count_[static_cast<std::size_t>(i)];
}

bool BlockLdlt::factorize_rows(const double* values, const std::vector<int>* rows, Workspace& ws,
                               const std::atomic<bool>* stop, int& computed)
{
  const int nb = blocks_;
  double* y = ws.y.data();
  const int count_rows = rows != nullptr ? static_cast<int>(rows->size()) : nb;
  for (int r = 0; r < count_rows; ++r) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      return false;
    }
    const int k = rows != nullptr ? (*rows)[static_cast<std::size_t>(r)] : r;
    // Row k of L by a sparse block triangular solve over its pattern, and its diagonal block.
    column_count_[static_cast<std::size_t>(k)] = 0;
    int top = scatter_row<false>(k, values, ws, 0);
    BlockMap yk(y + 9 * static_cast<std::ptrdiff_t>(k));
    Block d = yk;
    yk.setZero();
    for (; top < nb; ++top) {
      eliminate_column(k, ws.pattern[static_cast<std::size_t>(top)], y, d);
    }
    ++computed;
    if (!invert_positive(d, d_inverse_.data() + 9 * static_cast<std::ptrdiff_t>(k))) {
      return false;
    }
  }
  return true;
}

void BlockLdlt::share_top_rows(int group, const double* values, Workspace& ws, const std::atomic<bool>* stop)
{
  const int nb = blocks_;
  double* y = ws.y.data();
  double* share = shares_[static_cast<std::size_t>(group)].data();
  // The group's columns hold its own rows so far; the top rows come after them.
  for (const int i : split_.group_rows[static_cast<std::size_t>(group)]) {
    group_entries_[static_cast<std::size_t>(i)] = column_count_[static_cast<std::size_t>(i)];
  }
  for (std::size_t t = 0; t < split_.top_rows.size(); ++t) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      return;
    }
    // The group's part of row k's triangular solve; its updates of the top
    // columns (in y) and of D_k then move to the share.
    const int k = split_.top_rows[t];
    Block d_share = Block::Zero();
    for (int top = scatter_row<true>(k, values, ws, static_cast<char>(group)); top < nb; ++top) {
      eliminate_column(k, ws.pattern[static_cast<std::size_t>(top)], y, d_share);
    }
    double* out = share + 9 * static_cast<std::ptrdiff_t>(share_start_[t]);
    for (int p = top_pattern_start_[t]; p < top_pattern_start_[t + 1]; ++p, out += 9) {
      double* yj = y + 9 * static_cast<std::ptrdiff_t>(top_pattern_[static_cast<std::size_t>(p)]);
      std::copy(yj, yj + 9, out);
      std::fill(yj, yj + 9, 0.0);
    }
    BlockMap{out} = d_share;
  }
}

bool BlockLdlt::wait_for_column(std::size_t t, int column, const std::atomic<bool>* stop)
{
  if (t == 0) {
    return true;
  }
  const std::atomic<int>& previous = top_progress_[t - 1];
  if (previous.load(std::memory_order_acquire) > column) {
    return true;
  }
  const auto started = std::chrono::steady_clock::now();
  for (int spins = 1; previous.load(std::memory_order_acquire) <= column; ++spins) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      return false;
    }
    if (spins % 64 == 0 && std::chrono::steady_clock::now() - started > kTopRowWait) {
      // The other thread was descheduled: waiting for it row after row would
      // cost a time slice per row, so part 1 ends with its row.
      top_alone_.store(true, std::memory_order_relaxed);
      std::this_thread::yield();
    }
  }
  return true;
}

bool BlockLdlt::finish_top_rows(int part, int parts, const double* values, Workspace& ws,
                                const std::atomic<bool>* stop, int& computed)
{
  double* y = ws.y.data();
  const double* __restrict share0 = shares_[0].data();
  const double* __restrict share1 = shares_[1].data();
  for (;;) {
    if (parts > 1 && ((part > 0 && top_alone_.load(std::memory_order_relaxed)) ||
                      (stop != nullptr && stop->load(std::memory_order_relaxed)))) {
      return true;  // part 0 takes the rest (or a failure ends it)
    }
    const std::size_t t = next_top_row_.fetch_add(1, std::memory_order_relaxed);
    if (t >= split_.top_rows.size()) {
      return true;
    }
    const int k = split_.top_rows[t];
    column_count_[static_cast<std::size_t>(k)] = 0;
    // y = the two groups' shares, then A's entries over the top columns.
    std::ptrdiff_t s = 9 * static_cast<std::ptrdiff_t>(share_start_[t]);
    const int p_begin = top_pattern_start_[t];
    const int p_end = top_pattern_start_[t + 1];
    for (int p = p_begin; p <= p_end; ++p, s += 9) {
      const int j = p < p_end ? top_pattern_[static_cast<std::size_t>(p)] : k;
      double* yj = y + 9 * static_cast<std::ptrdiff_t>(j);
      for (int q = 0; q < 9; ++q) {
        yj[q] = share0[s + q] + share1[s + q];
      }
    }
    (void)scatter_row<true>(k, values, ws, kTop);
    BlockMap yk(y + 9 * static_cast<std::ptrdiff_t>(k));
    Block d = yk;
    yk.setZero();
    std::atomic<int>& progress = top_progress_[t];
    for (int p = p_begin; p < p_end; ++p) {
      const int i = top_pattern_[static_cast<std::size_t>(p)];
      // Column i is complete once the row before this one went past it: the
      // columns then get their entries in row order, as on one thread.
      if (!wait_for_column(t, i, stop)) {
        for (int q = p; q < p_end; ++q) {  // leave y cleared for the next factorisation
          std::fill_n(y + 9 * static_cast<std::ptrdiff_t>(top_pattern_[static_cast<std::size_t>(q)]), 9, 0.0);
        }
        return false;
      }
      eliminate_column(k, i, y, d);
      progress.store(p + 1 < p_end ? top_pattern_[static_cast<std::size_t>(p) + 1] : k,
                     std::memory_order_release);
    }
    ++computed;
    if (!invert_positive(d, d_inverse_.data() + 9 * static_cast<std::ptrdiff_t>(k))) {
      return false;
    }
    // Rows end in order: then the rows in flight are always two consecutive
    // ones, and the row after this one need only wait on this one.
    if (!wait_for_column(t, kTopRowDone - 1, stop)) {
      return false;
    }
    progress.store(kTopRowDone, std::memory_order_release);
  }
}

bool BlockLdlt::factorize_positive(const Matrix& a)
{
  if (a.rows() != rows() || a.cols() != rows()) {
    throw std::invalid_argument("BlockLdlt: the matrix is not the analysed size");
  }
  // Tags left by the last factorisation's row k would stop row k's walk early.
  // y needs no reset: a row clears every block it scattered before its pivot
  // test, and a stopped thread stops between rows.
  for (Workspace& ws : workspace_) {
    std::fill(ws.tags.begin(), ws.tags.end(), -1);
  }
  const double* values = a.valuePtr();
  pivots_computed_ = 0;
  if (!split_.parallel()) {
    return factorize_rows(values, nullptr, workspace_[0], nullptr, pivots_computed_);
  }
  // Each group's rows, then its share of the top rows (its columns' updates of
  // them), on its own thread when there are two; then the top rows.
  for (std::atomic<int>& progress : top_progress_) {
    progress.store(-1, std::memory_order_relaxed);  // no top row has started
  }
  next_top_row_.store(0, std::memory_order_relaxed);
  top_alone_.store(false, std::memory_order_relaxed);
  return factorize_split(
      threads_ >= 2, true, pivots_computed_,
      [&](int g, const std::atomic<bool>* stop, int& computed) {
        if (!factorize_rows(values, &split_.group_rows[g], workspace_[g], stop, computed)) {
          return false;
        }
        share_top_rows(g, values, workspace_[g], stop);
        return true;
      },
      [&](int part, int parts, const std::atomic<bool>* stop, int& computed) {
        return finish_top_rows(part, parts, values, workspace_[static_cast<std::size_t>(part)], stop,
                               computed);
      });
}

namespace {

// The triangular solves' column operations on z, a block of `stride` doubles per vertex: column k's
// updates of the rows below it, z_r -= L_rk z_k (at index_of[r] when index_of is given: the top
// rows' sums), and its gather from them, z_k -= sum_r L_rk^T z_r.
struct PortableSolveColumns {
  static constexpr int stride = 3;
  static void subtract(double* z, const int* index_of, const int* rows, const double* lx, int begin, int end,
                       const double* zk_in)
  {
    const Eigen::Vector3d zk = Eigen::Map<const Eigen::Vector3d>(zk_in);
    for (int p = begin; p < end; ++p) {
      const int r = index_of != nullptr ? index_of[rows[p]] : rows[p];
      Eigen::Map<Eigen::Vector3d>(z + 3 * static_cast<std::ptrdiff_t>(r)).noalias() -=
          ConstBlockMap(lx + 9 * static_cast<std::ptrdiff_t>(p)) * zk;
    }
  }
  static void gather(const double* z, const int* rows, const double* lx, int begin, int end, double* zk_out)
  {
    Eigen::Vector3d zk = Eigen::Map<const Eigen::Vector3d>(zk_out);
    for (int p = begin; p < end; ++p) {
      zk.noalias() -= ConstBlockMap(lx + 9 * static_cast<std::ptrdiff_t>(p)).transpose() *
                      Eigen::Map<const Eigen::Vector3d>(z + 3 * static_cast<std::ptrdiff_t>(rows[p]));
    }
    Eigen::Map<Eigen::Vector3d>{zk_out} = zk;
  }
};

#if defined(__x86_64__)
// The same with AVX2 and FMA on blocks of four doubles (the fourth a pad, never read as a value: it
// takes the products of L's neighbouring entries, and the gathers leave it out), so that a block's
// three values load and store as one register.
struct FusedSolveColumns {
  static constexpr int stride = 4;
  [[gnu::target("avx2,fma")]] static void subtract(double* z, const int* index_of, const int* rows,
                                                   const double* lx, int begin, int end, const double* zk)
  {
    const __m256d z0 = _mm256_set1_pd(zk[0]);
    const __m256d z1 = _mm256_set1_pd(zk[1]);
    const __m256d z2 = _mm256_set1_pd(zk[2]);
    for (int p = begin; p < end; ++p) {
      const double* l = lx + 9 * static_cast<std::ptrdiff_t>(p);
      const int r = index_of != nullptr ? index_of[rows[p]] : rows[p];
      double* zr = z + 4 * static_cast<std::ptrdiff_t>(r);
      __m256d acc = _mm256_loadu_pd(zr);
      acc = _mm256_fnmadd_pd(_mm256_loadu_pd(l), z0, acc);                                   // L(0..2, 0)
      acc = _mm256_fnmadd_pd(_mm256_loadu_pd(l + 3), z1, acc);                               // L(0..2, 1)
      acc = _mm256_fnmadd_pd(_mm256_permute4x64_pd(_mm256_loadu_pd(l + 5), 0xF9), z2, acc);  // 1, 2, 3, 3
      _mm256_storeu_pd(zr, acc);
    }
  }
  [[gnu::target("avx2,fma")]] static void gather(const double* z, const int* rows, const double* lx,
                                                 int begin, int end, double* zk)
  {
    __m256d s0 = _mm256_setzero_pd();
    __m256d s1 = _mm256_setzero_pd();
    __m256d s2 = _mm256_setzero_pd();
    for (int p = begin; p < end; ++p) {
      const double* l = lx + 9 * static_cast<std::ptrdiff_t>(p);
      const __m256d zr = _mm256_loadu_pd(z + 4 * static_cast<std::ptrdiff_t>(rows[p]));
      s0 = _mm256_fmadd_pd(_mm256_loadu_pd(l), zr, s0);
      s1 = _mm256_fmadd_pd(_mm256_loadu_pd(l + 3), zr, s1);
      s2 = _mm256_fmadd_pd(_mm256_permute4x64_pd(_mm256_loadu_pd(l + 5), 0xF9), zr, s2);
    }
    alignas(32) double t[3][4];
    _mm256_store_pd(t[0], s0);
    _mm256_store_pd(t[1], s1);
    _mm256_store_pd(t[2], s2);
    for (int c = 0; c < 3; ++c) {
      zk[c] -= (t[c][0] + t[c][1]) + t[c][2];
    }
  }
};
#endif

}  // namespace

void BlockLdlt::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) const
{
#if defined(__x86_64__)
  if (kernel_ == BlockKernel::avx2_fma) {
    solve_by_columns<FusedSolveColumns>(b, x);
    return;
  }
#endif
  solve_by_columns<PortableSolveColumns>(b, x);
}

template <class Columns>
void BlockLdlt::solve_by_columns(const Eigen::VectorXd& b, Eigen::VectorXd& x) const
{
  constexpr int stride = Columns::stride;
  const int nb = blocks_;
  std::vector<double> z(stride * static_cast<std::size_t>(nb), 0.0);
  for (int k = 0; k < nb; ++k) {
    for (int c = 0; c < 3; ++c) {
      z[stride * static_cast<std::size_t>(k) + c] = b[3 * order_[static_cast<std::size_t>(k)] + c];
    }
  }
  const int* rows = row_index_.data();
  const double* lx = lx_.data();
  const auto at = [&](int k) { return z.data() + stride * static_cast<std::ptrdiff_t>(k); };
  // L z = b by columns: column k's updates of the rows below it. A group's
  // columns update only its own rows and the top rows (after them in the
  // column); the latter go to the group's own sums, which the top rows add
  // before their columns run.
  const auto forward_column = [&](int k) {
    Columns::subtract(z.data(), nullptr, rows, lx, column_start_[static_cast<std::size_t>(k)],
                      column_start_[static_cast<std::size_t>(k) + 1], at(k));
  };
  const auto forward_group_column = [&](int k, double* top_sums) {
    const int begin = column_start_[static_cast<std::size_t>(k)];
    const int group_end = begin + group_entries_[static_cast<std::size_t>(k)];
    Columns::subtract(z.data(), nullptr, rows, lx, begin, group_end, at(k));
    Columns::subtract(top_sums, top_index_.data(), rows, lx, group_end,
                      column_start_[static_cast<std::size_t>(k) + 1], at(k));
  };
  const auto diagonal = [&](int k) {  // D z = z
    Eigen::Map<Eigen::Vector3d> zk(at(k));
    const Eigen::Vector3d value = zk;
    zk.noalias() = ConstBlockMap(d_inverse_.data() + 9 * static_cast<std::ptrdiff_t>(k)) * value;
  };
  // L^T z = z by columns in reverse: column k gathers from the rows below it,
  // which are its own group's or top rows, so the top rows go first and then
  // the two groups apart, each sum in the same order as on one thread.
  const auto backward_column = [&](int k) {
    Columns::gather(z.data(), rows, lx, column_start_[static_cast<std::size_t>(k)],
                    column_start_[static_cast<std::size_t>(k) + 1], at(k));
  };
  // A split factor is solved by its split, each group's columns on the thread that factorised
  // them: a sweep on one thread would pull the other group's columns into its own core's cache,
  // and the next factorisation would wait for them to come back (docs/notes/block-factorisation.md,
  // "The back-solve on two threads"). The choice does not depend on the thread count.
  if (!split_.parallel()) {
    for (int k = 0; k < nb; ++k) {
      forward_column(k);
    }
    for (int k = 0; k < nb; ++k) {
      diagonal(k);
    }
    for (int k = nb - 1; k >= 0; --k) {
      backward_column(k);
    }
  } else {
    // Like the factorisation, the split is used whatever the thread count, so
    // one thread and two give the same solution.
    const std::vector<int>& top = split_.top_rows;
    std::vector<double> top_sums[2];
    const auto forward_group = [&](int g) {
      top_sums[g].assign(stride * top.size(), 0.0);
      for (const int k : split_.group_rows[g]) {
        forward_group_column(k, top_sums[g].data());
      }
      for (const int k : split_.group_rows[g]) {
        diagonal(k);
      }
    };
    const auto backward_group = [&](int g) {
      const std::vector<int>& group = split_.group_rows[g];
      for (auto k = group.rbegin(); k != group.rend(); ++k) {
        backward_column(*k);
      }
    };
    const bool two_threads = threads_ >= 2;
    run_two_parts(two_threads, forward_group);
    for (std::size_t t = 0; t < top.size(); ++t) {
      for (int c = 0; c < 3; ++c) {
        at(top[t])[c] += top_sums[0][stride * t + c];
        at(top[t])[c] += top_sums[1][stride * t + c];
      }
    }
    for (const int k : top) {
      forward_column(k);
    }
    for (const int k : top) {
      diagonal(k);
    }
    for (auto k = top.rbegin(); k != top.rend(); ++k) {
      backward_column(*k);
    }
    run_two_parts(two_threads, backward_group);
  }
  x.resize(3 * static_cast<Eigen::Index>(nb));
  for (int k = 0; k < nb; ++k) {
    for (int c = 0; c < 3; ++c) {
      x[3 * order_[static_cast<std::size_t>(k)] + c] = at(k)[c];
    }
  }
}

}  // namespace thermoform::sim
