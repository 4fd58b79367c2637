// A serial multifrontal LL^T of the random sheet systems in BlockLdlt's vertex order, timed against
// BlockLdlt on one thread (docs/notes/solver-speed.md, "The slope in flops"). Fronts are the
// fundamental supernodes, dense: F11, a padded L21 panel and the update matrix; the panel's
// triangular solve and the update C -= L21 L21^T run through an AVX2 8 x 4 kernel.
//   multifrontal-against-block-ldlt [RELAX]   (RELAX: the amalgamation's share of explicit zeros; 0: none)
// Built only with -DTHERMOFORM_MULTIFRONTAL_EXPERIMENT=ON; needs a processor with AVX2 and FMA.
#include <immintrin.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "mesh/sheet_mesher.hpp"
#include "solver/block_ldlt.hpp"
#include "solver/factorization_timing.hpp"

using namespace thermoform::sim;
using Matrix = Eigen::SparseMatrix<double>;
using Clock = std::chrono::steady_clock;

[[gnu::target("avx2,fma")]] static void kernel8x4(int K, const double* a, int lda, const double* b, int ldb,
                                                  double* c, int ldc)
{
  __m256d c00 = _mm256_loadu_pd(c), c01 = _mm256_loadu_pd(c + ldc), c02 = _mm256_loadu_pd(c + 2 * ldc),
          c03 = _mm256_loadu_pd(c + 3 * ldc);
  __m256d c10 = _mm256_loadu_pd(c + 4), c11 = _mm256_loadu_pd(c + ldc + 4),
          c12 = _mm256_loadu_pd(c + 2 * ldc + 4), c13 = _mm256_loadu_pd(c + 3 * ldc + 4);
  for (int k = 0; k < K; ++k) {
    const __m256d a0 = _mm256_loadu_pd(a + k * lda);
    const __m256d a1 = _mm256_loadu_pd(a + k * lda + 4);
    __m256d bb = _mm256_broadcast_sd(b + k * ldb);
    c00 = _mm256_fnmadd_pd(a0, bb, c00);
    c10 = _mm256_fnmadd_pd(a1, bb, c10);
    bb = _mm256_broadcast_sd(b + k * ldb + 1);
    c01 = _mm256_fnmadd_pd(a0, bb, c01);
    c11 = _mm256_fnmadd_pd(a1, bb, c11);
    bb = _mm256_broadcast_sd(b + k * ldb + 2);
    c02 = _mm256_fnmadd_pd(a0, bb, c02);
    c12 = _mm256_fnmadd_pd(a1, bb, c12);
    bb = _mm256_broadcast_sd(b + k * ldb + 3);
    c03 = _mm256_fnmadd_pd(a0, bb, c03);
    c13 = _mm256_fnmadd_pd(a1, bb, c13);
  }
  _mm256_storeu_pd(c, c00);
  _mm256_storeu_pd(c + ldc, c01);
  _mm256_storeu_pd(c + 2 * ldc, c02);
  _mm256_storeu_pd(c + 3 * ldc, c03);
  _mm256_storeu_pd(c + 4, c10);
  _mm256_storeu_pd(c + ldc + 4, c11);
  _mm256_storeu_pd(c + 2 * ldc + 4, c12);
  _mm256_storeu_pd(c + 3 * ldc + 4, c13);
}

struct Multifrontal {
  int nb = 0;
  std::vector<int> order, pos;
  std::vector<int> sn_start;              // supernode s: positions sn_start[s]..sn_start[s+1]
  std::vector<int> sn_parent;             // -1 at a root
  std::vector<std::vector<int>> sn_rows;  // positions below, increasing
  std::vector<std::vector<int>> sn_children;
  // A's lower entries per supernode: (front row dof, front col dof, value index)
  std::vector<std::vector<std::array<int, 3>>> assembly;
  std::vector<std::vector<std::array<int, 2>>> to_f11, to_p;  // (offset, value index)
  // numeric
  std::vector<std::vector<double>> l11, l21;  // per supernode (n1 x n1 lower, n2 x n1), column-major
  std::vector<std::vector<double>> update;    // per supernode, ldp x ldp
  std::vector<int> ldp;
  double flops = 0;

  // relax: merge a supernode into its parent when it is the parent's last child and the merged
  // front's explicit zeros in its columns stay below `relax` of their entries (0: fundamental only).
  void analyze(const Matrix& a, const std::vector<int>& ord, double relax = 0.0, bool postordered = false)
  {
    nb = static_cast<int>(a.rows() / 3);
    order = ord;
    pos.assign(nb, 0);
    for (int k = 0; k < nb; ++k)
      pos[order[k]] = k;
    // vertex adjacency in positions
    std::vector<std::vector<int>> adj(nb);
    for (int col = 0; col < a.outerSize(); ++col)
      for (Matrix::InnerIterator it(a, col); it; ++it) {
        const int rb = pos[it.row() / 3], cb = pos[col / 3];
        if (rb != cb)
          adj[cb].push_back(rb);
      }
    for (auto& l : adj) {
      std::sort(l.begin(), l.end());
      l.erase(std::unique(l.begin(), l.end()), l.end());
    }
    // etree and counts (Liu)
    std::vector<int> parent(nb, -1), counts(nb, 0), tags(nb, -1);
    for (int k = 0; k < nb; ++k) {
      tags[k] = k;
      for (int i0 : adj[k]) {
        if (i0 >= k)
          continue;
        for (int i = i0; i < k && tags[i] != k; i = parent[i]) {
          if (parent[i] < 0)
            parent[i] = k;
          ++counts[i];
          tags[i] = k;
        }
      }
    }
    if (relax > 0.0 && !postordered) {
      // A postorder of the tree, so that a node's last child ends right before it.
      std::vector<std::vector<int>> kids(nb);
      std::vector<int> roots;
      for (int j = 0; j < nb; ++j)
        (parent[j] >= 0 ? kids[parent[j]] : roots).push_back(j);
      std::vector<int> post;
      post.reserve(nb);
      std::vector<std::pair<int, std::size_t>> stack;
      for (int root : roots) {
        stack.push_back({root, 0});
        while (!stack.empty()) {
          auto& [node, next] = stack.back();
          if (next < kids[node].size()) {
            const int child = kids[node][next++];
            stack.push_back({child, 0});
          } else {
            post.push_back(node);
            stack.pop_back();
          }
        }
      }
      std::vector<int> reordered(nb);
      for (int k = 0; k < nb; ++k)
        reordered[k] = order[post[k]];
      analyze(a, reordered, relax, true);
      return;
    }
    std::vector<int> children(nb, 0);
    for (int j = 0; j < nb; ++j)
      if (parent[j] >= 0)
        ++children[parent[j]];
    sn_start.clear();
    for (int j = 0; j < nb; ++j) {
      const bool fundamental =
          j > 0 && parent[j - 1] == j && counts[j - 1] == counts[j] + 1 && children[j] == 1;
      if (!fundamental)
        sn_start.push_back(j);
    }
    sn_start.push_back(nb);
    if (relax > 0.0) {
      // Bottom-up over the fundamental supernodes: merge s into the one after it when that one holds
      // s's parent column and the zeros stay below `relax`. counts[j] + 1 entries are real in column j.
      // A stack of merged groups (their first columns); a parent takes in the groups just before it
      // while each is its child, so that a node's leaves fold in one after the other.
      std::vector<int> merged;
      for (std::size_t q = 0; q + 1 < sn_start.size(); ++q) {
        int p_first = sn_start[q];
        const int p_last = sn_start[q + 1] - 1;
        const int below = counts[p_last];  // the parent's structure below it
        while (!merged.empty()) {
          const int child_first = merged.back(), child_last = p_first - 1;
          if (parent[child_last] < p_first || parent[child_last] > p_last) {
            break;
          }
          double zeros = 0.0;
          double entries = 0.0;
          for (int j = child_first; j <= p_last; ++j) {
            const double in_front = (p_last - j) + below + 1.0;
            zeros += in_front - (counts[j] + 1.0);
            entries += in_front;
          }
          if (zeros > relax * entries) {
            break;
          }
          p_first = child_first;
          merged.pop_back();
        }
        merged.push_back(p_first);
      }
      merged.push_back(nb);
      sn_start = merged;
    }
    const int ns = static_cast<int>(sn_start.size()) - 1;
    std::vector<int> sn_of(nb);
    for (int s = 0; s < ns; ++s)
      for (int j = sn_start[s]; j < sn_start[s + 1]; ++j)
        sn_of[j] = s;
    sn_parent.assign(ns, -1);
    sn_children.assign(ns, {});
    for (int s = 0; s < ns; ++s) {
      const int p = parent[sn_start[s + 1] - 1];
      if (p >= 0) {
        sn_parent[s] = sn_of[p];
        sn_children[sn_of[p]].push_back(s);
      }
    }
    // structures
    sn_rows.assign(ns, {});
    std::vector<int> mark(nb, -1);
    for (int s = 0; s < ns; ++s) {
      const int first = sn_start[s], last = sn_start[s + 1] - 1;
      std::vector<int>& rows = sn_rows[s];
      for (int j = first; j <= last; ++j)
        for (int i : adj[j])
          if (i > last && mark[i] != s) {
            mark[i] = s;
            rows.push_back(i);
          }
      for (int c : sn_children[s])
        for (int i : sn_rows[c])
          if (i > last && mark[i] != s) {
            mark[i] = s;
            rows.push_back(i);
          }
      std::sort(rows.begin(), rows.end());
    }
    // assembly lists: A's entries (row dof >= col dof in position order) in columns of s
    assembly.assign(ns, {});
    std::vector<int> local(nb, -1);
    for (int s = 0; s < ns; ++s) {
      const int first = sn_start[s], last = sn_start[s + 1] - 1, w = last - first + 1;
      for (int j = first; j <= last; ++j)
        local[j] = j - first;
      for (std::size_t q = 0; q < sn_rows[s].size(); ++q)
        local[sn_rows[s][q]] = w + static_cast<int>(q);
      for (int j = first; j <= last; ++j)
        for (int c = 0; c < 3; ++c) {
          const int col = 3 * order[j] + c;
          for (int p = a.outerIndexPtr()[col]; p < a.outerIndexPtr()[col + 1]; ++p) {
            const int row = a.innerIndexPtr()[p];
            const int ipos = pos[row / 3];
            const int fr = 3 * local[ipos] + row % 3, fc = 3 * local[j] + c;
            if (ipos < j || (ipos == j && row % 3 < c))
              continue;
            if (local[ipos] < 0)
              std::abort();
            assembly[s].push_back({fr, fc, p});
          }
        }
      for (int j = first; j <= last; ++j)
        local[j] = -1;
      for (int i : sn_rows[s])
        local[i] = -1;
    }
    to_f11.assign(ns, {});
    to_p.assign(ns, {});
    for (int s = 0; s < ns; ++s) {
      const int n1 = 3 * (sn_start[s + 1] - sn_start[s]);
      const int ld = (3 * static_cast<int>(sn_rows[s].size()) + 7) / 8 * 8;
      for (const auto& e : assembly[s]) {
        if (e[0] < n1) {
          to_f11[s].push_back({e[0] + e[1] * n1, e[2]});
        } else {
          to_p[s].push_back({e[0] - n1 + e[1] * ld, e[2]});
        }
      }
    }
    l11.assign(ns, {});
    l21.assign(ns, {});
    update.assign(ns, {});
    ldp.assign(ns, 0);
    flops = 0;
    for (int s = 0; s < ns; ++s) {
      const double n1 = 3.0 * (sn_start[s + 1] - sn_start[s]), n2 = 3.0 * sn_rows[s].size();
      flops += n1 * n1 * n1 / 3 + n2 * n1 * n1 + n2 * n2 * n1;
    }
  }

  bool factorize(const Matrix& a)
  {
    const int ns = static_cast<int>(sn_start.size()) - 1;
    const double* values = a.valuePtr();
    std::vector<int> local(nb, -1);
    std::vector<int> target;
    for (int s = 0; s < ns; ++s) {
      const int first = sn_start[s], last = sn_start[s + 1] - 1, w = last - first + 1;
      const int r = static_cast<int>(sn_rows[s].size());
      const int n1 = 3 * w, n2 = 3 * r, ld = (n2 + 7) / 8 * 8;
      ldp[s] = ld;
      std::vector<double>& f11 = l11[s];
      std::vector<double>& p = l21[s];
      std::vector<double>& u = update[s];
      f11.assign(static_cast<std::size_t>(n1) * n1, 0.0);
      p.assign(static_cast<std::size_t>(ld) * n1, 0.0);
      u.assign(static_cast<std::size_t>(ld) * ld, 0.0);
      for (const auto& e : to_f11[s])
        f11[e[0]] += values[e[1]];
      for (const auto& e : to_p[s])
        p[e[0]] += values[e[1]];
      for (int j = first; j <= last; ++j)
        local[j] = j - first;
      for (int q = 0; q < r; ++q)
        local[sn_rows[s][q]] = w + q;
      for (int c : sn_children[s]) {
        const std::vector<int>& crows = sn_rows[c];
        const int cr = static_cast<int>(crows.size()), cld = ldp[c];
        const double* uc = update[c].data();
        target.resize(cr);
        int split = 0;  // child rows [0, split) map into s's columns
        for (int q = 0; q < cr; ++q) {
          target[q] = local[crows[q]];
          if (target[q] < w)
            split = q + 1;
        }
        for (int qb = 0; qb < cr; ++qb) {
          const int lb = target[qb];
          for (int cc = 0; cc < 3; ++cc) {
            const double* ucol = uc + static_cast<std::size_t>(3 * qb + cc) * cld;
            if (lb < w) {
              double* fcol = f11.data() + static_cast<std::size_t>(3 * lb + cc) * n1;
              double* pcol = p.data() + static_cast<std::size_t>(3 * lb + cc) * ld;
              for (int rr = cc; rr < 3; ++rr)
                fcol[3 * lb + rr] += ucol[3 * qb + rr];
              for (int qa = qb + 1; qa < split; ++qa) {
                double* d = fcol + 3 * target[qa];
                const double* v = ucol + 3 * qa;
                d[0] += v[0];
                d[1] += v[1];
                d[2] += v[2];
              }
              for (int qa = std::max(qb + 1, split); qa < cr; ++qa) {
                double* d = pcol + 3 * (target[qa] - w);
                const double* v = ucol + 3 * qa;
                d[0] += v[0];
                d[1] += v[1];
                d[2] += v[2];
              }
            } else {
              double* col = u.data() + static_cast<std::size_t>(3 * (lb - w) + cc) * ld;
              for (int rr = cc; rr < 3; ++rr)
                col[3 * (lb - w) + rr] += ucol[3 * qb + rr];
              for (int qa = qb + 1; qa < cr; ++qa) {
                double* d = col + 3 * (target[qa] - w);
                const double* v = ucol + 3 * qa;
                d[0] += v[0];
                d[1] += v[1];
                d[2] += v[2];
              }
            }
          }
        }
        std::vector<double>().swap(update[c]);
      }
      Eigen::Map<Eigen::MatrixXd> top(f11.data(), n1, n1);
      Eigen::Ref<Eigen::MatrixXd> top_ref = top;
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(top_ref);
      if (llt.info() != Eigen::Success)
        return false;
      if (n2 > 0) {
        Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> panel(p.data(), n2, n1,
                                                                   Eigen::OuterStride<>(ld));
        {
          // P = P L11^-T in column blocks of 4: the block's update by the columns before it (8x4
          // kernel), then the small triangular solve.
          for (int kb = 0; kb < n1; kb += 4) {
            const int nbk = std::min(4, n1 - kb);
            if (kb > 0) {
              if (nbk == 4) {
                for (int i = 0; i < ld; i += 8)
                  kernel8x4(kb, p.data() + i, ld, f11.data() + kb, n1,
                            p.data() + i + static_cast<std::size_t>(kb) * ld, ld);
              } else {
                for (int jj = 0; jj < nbk; ++jj) {
                  double* pc = p.data() + static_cast<std::size_t>(kb + jj) * ld;
                  for (int k = 0; k < kb; ++k) {
                    const double l = f11[kb + jj + static_cast<std::size_t>(k) * n1];
                    const double* pk = p.data() + static_cast<std::size_t>(k) * ld;
                    for (int i = 0; i < n2; ++i)
                      pc[i] -= pk[i] * l;
                  }
                }
              }
            }
            for (int jj = 0; jj < nbk; ++jj) {
              const int k = kb + jj;
              double* pc = p.data() + static_cast<std::size_t>(k) * ld;
              for (int j = kb; j < k; ++j) {
                const double l = f11[k + static_cast<std::size_t>(j) * n1];
                const double* pj = p.data() + static_cast<std::size_t>(j) * ld;
                for (int i = 0; i < n2; ++i)
                  pc[i] -= pj[i] * l;
              }
              const double inv = 1.0 / f11[k + static_cast<std::size_t>(k) * n1];
              for (int i = 0; i < n2; ++i)
                pc[i] *= inv;
            }
          }
        }
        for (int j = 0; j < ld; j += 4)
          for (int i = j & ~7; i < ld; i += 8)
            kernel8x4(n1, p.data() + i, ld, p.data() + j, ld, u.data() + i + static_cast<std::size_t>(j) * ld,
                      ld);
      }
      for (int j = first; j <= last; ++j)
        local[j] = -1;
      for (int i : sn_rows[s])
        local[i] = -1;
    }
    return true;
  }

  Eigen::VectorXd solve(const Eigen::VectorXd& b) const
  {
    const int ns = static_cast<int>(sn_start.size()) - 1;
    Eigen::VectorXd z(3 * nb);
    for (int k = 0; k < nb; ++k)
      for (int c = 0; c < 3; ++c)
        z[3 * k + c] = b[3 * order[k] + c];
    for (int s = 0; s < ns; ++s) {
      const int first = sn_start[s], w = sn_start[s + 1] - first, n1 = 3 * w,
                n2 = 3 * static_cast<int>(sn_rows[s].size());
      Eigen::Map<const Eigen::MatrixXd> l(l11[s].data(), n1, n1);
      auto zs = z.segment(3 * first, n1);
      l.triangularView<Eigen::Lower>().solveInPlace(zs);
      for (int i = 0; i < n2; ++i) {
        double sum = 0;
        for (int k = 0; k < n1; ++k)
          sum += l21[s][i + static_cast<std::size_t>(k) * ldp[s]] * zs[k];
        z[3 * sn_rows[s][i / 3] + i % 3] -= sum;
      }
    }
    for (int s = ns - 1; s >= 0; --s) {
      const int first = sn_start[s], w = sn_start[s + 1] - first, n1 = 3 * w,
                n2 = 3 * static_cast<int>(sn_rows[s].size());
      Eigen::Map<const Eigen::MatrixXd> l(l11[s].data(), n1, n1);
      Eigen::VectorXd zs = z.segment(3 * first, n1);
      for (int k = 0; k < n1; ++k) {
        double sum = 0;
        for (int i = 0; i < n2; ++i)
          sum += l21[s][i + static_cast<std::size_t>(k) * ldp[s]] * z[3 * sn_rows[s][i / 3] + i % 3];
        zs[k] -= sum;
      }
      l.transpose().triangularView<Eigen::Upper>().solveInPlace(zs);
      z.segment(3 * first, n1) = zs;
    }
    Eigen::VectorXd x(3 * nb);
    for (int k = 0; k < nb; ++k)
      for (int c = 0; c < 3; ++c)
        x[3 * order[k] + c] = z[3 * k + c];
    return x;
  }
};

int main(int argc, char** argv)
{
  const double relax = argc > 1 ? std::atof(argv[1]) : 0.0;
  for (int side : {36, 72, 142}) {
    const double cells = side - 1;
    const SheetMesh sheet = make_sheet_mesh(cells, cells, 0.5 * (1.0 + 1e-9));
    const Matrix a = random_sheet_system(sheet.triangles, static_cast<int>(sheet.rest_mm.rows()), 1e-3, 1);
    BlockLdlt blocks;
    blocks.analyze(a, 1);
    Multifrontal mf;
    auto t0 = Clock::now();
    mf.analyze(a, blocks.elimination_order(), relax);
    const double analyze_ms = 1e3 * std::chrono::duration<double>(Clock::now() - t0).count();
    double block_ms = 0, mf_ms = 0;
    const int reps = side < 50 ? 200 : side < 100 ? 40 : 10;
    for (int q = 0; q < reps; ++q) {
      auto t1 = Clock::now();
      if (!blocks.factorize_positive(a))
        std::abort();
      auto t2 = Clock::now();
      if (!mf.factorize(a))
        std::abort();
      auto t3 = Clock::now();
      block_ms += 1e3 * std::chrono::duration<double>(t2 - t1).count() / reps;
      mf_ms += 1e3 * std::chrono::duration<double>(t3 - t2).count() / reps;
    }
    const Eigen::VectorXd b = Eigen::VectorXd::Ones(a.rows());
    Eigen::VectorXd xb;
    blocks.solve(b, xb);
    const Eigen::VectorXd xm = mf.solve(b);
    int big = 0;
    for (std::size_t s = 0; s + 1 < mf.sn_start.size(); ++s)
      big += mf.sn_start[s + 1] - mf.sn_start[s] >= 16;
    std::printf(
        "%zu triangles: supernodes %zu (%d of >= 16 vertices), front flops %.1f M (blocks %.1f M), analyze "
        "%.1f ms; "
        "one thread: blocks %.2f ms, multifrontal %.2f ms; solutions differ by %.1e\n",
        static_cast<std::size_t>(sheet.triangles.rows()), mf.sn_start.size() - 1, big, mf.flops * 1e-6,
        blocks.factorization_flops() * 1e-6, analyze_ms, block_ms, mf_ms, (xb - xm).norm() / xb.norm());
  }
}
