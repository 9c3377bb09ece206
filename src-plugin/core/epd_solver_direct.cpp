// The direct solve of epd::StepSolver: the KKT system of a sweep (system atoms and active contact
// rows) gathered on every rank in one order fixed by the atom IDs, factorised by a sparse LDL^T
// (Eigen; a pivoting LU as the fallback) and refined against the operator itself. Every rank
// solves the same matrix, so the result has the same bits on any decomposition; no Krylov
// iteration depends on how the network is conditioned (a deposit's Delassus operator is a
// weighted graph Laplacian: MINRES with a diagonal preconditioner needs thousands of iterations
// on it).

#include "epd_step_solver.h"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseLU>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <tuple>

namespace epd {

namespace {

  // The rows' regularisation, relative to J W J^T: makes the matrix quasi-definite (the rows of a
  // redundant network are dependent) while refinement removes its effect in a pass or two.
  constexpr double kRegularisation = 1e-10;

  // Records gathered from every rank, flat doubles (IDs are exact in a double up to 2^53).
  // (the offsets of the fields in a record)
  struct AtomRecord {    // a system atom: W^-1 and W as xx yy zz xy xz yz
    static constexpr int kId = 0, kRhs = 1, kInverseGain = 4, kGain = 10, kWidth = 16;
  };
  struct CouplingRecord {    // a lubrication coupling, from the side of the higher ID
    static constexpr int kIdI = 0, kIdJ = 1, kBeta = 2, kNormal = 3, kWidth = 6;
  };
  // An active contact row, from the non-mirror copy: partner 0 for an electrode; kind 0
  // electrode, 1 fixed partner, 2 pair (the partner an unknown); row 0 normal, 1 and 2 tangents;
  // the preconditioner's weight 1/(J W J^T). Its first kKeyWidth fields are its key.
  struct RowRecord {
    static constexpr int kIdI = 0, kIdJ = 1, kKind = 2, kRow = 3, kDirection = 4, kRhs = 7,
                         kWeight = 8, kWidth = 9, kKeyWidth = 7;
  };

  // A row's key: the copy's atom, partner, contact kind, row and direction (a pair across two
  // periodic images holds two contacts with the same IDs). The mirror copy looks up its twin by the
  // reversed IDs and the negated direction (the same bits by construction, see epd::Contact).
  using RowKey = std::tuple<double, double, double, double, double, double, double>;
  RowKey row_key(const double *rec)
  {
    static_assert(RowRecord::kKeyWidth == 7, "a key of seven fields");
    return RowKey(rec[0], rec[1], rec[2], rec[3], rec[4], rec[5], rec[6]);
  }
  double kind_code(ContactKind kind)
  {
    return kind == ContactKind::Wall ? 0.0 : kind == ContactKind::Fixed ? 1.0 : 2.0;
  }

  // Symmetric 3x3 from xx yy zz xy xz yz, applied to v.
  void apply_sym(const double *s, const double *v, double *out)
  {
    out[0] = s[0] * v[0] + s[3] * v[1] + s[4] * v[2];
    out[1] = s[3] * v[0] + s[1] * v[1] + s[5] * v[2];
    out[2] = s[4] * v[0] + s[5] * v[1] + s[2] * v[2];
  }

  void sym_of(const double col[3][3], double *s)
  {
    s[0] = col[0][0], s[1] = col[1][1], s[2] = col[2][2];
    s[3] = 0.5 * (col[0][1] + col[1][0]);
    s[4] = 0.5 * (col[0][2] + col[2][0]);
    s[5] = 0.5 * (col[1][2] + col[2][1]);
  }

}    // namespace

// LDL^T of the regularised (quasi-definite) matrix, with the pattern it was analysed for (the
// fill-reducing ordering and the symbolic factorisation are kept while the pattern recurs).
struct PatternFactor {
  std::vector<int> outer, inner;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt;
  bool analysed = false;
  std::uint64_t last_use = 0;

  bool matches(const Eigen::SparseMatrix<double> &m) const
  {
    return analysed && outer.size() == (size_t) m.outerSize() + 1 &&
           inner.size() == (size_t) m.nonZeros() &&
           std::equal(outer.begin(), outer.end(), m.outerIndexPtr()) &&
           std::equal(inner.begin(), inner.end(), m.innerIndexPtr());
  }
};

// The sweeps of a step alternate between a few active sets (the contacts held at its start, then
// with those it closes; the predictor and the corrector pass alike), and a resting deposit keeps
// them from step to step: their analyses are kept, the least recently used one replaced.
constexpr int kKeptPatterns = 4;

struct DirectSystem {
  std::vector<double> mine, atoms, couplings, rows;    // gathered records
  std::vector<double> ids;                             // sorted IDs of the system atoms
  std::vector<int> atom_order, coupling_order, row_order;
  std::vector<int> slots;           // per active row of this rank: its unknown
  std::vector<int> row_position;    // per gathered row record: its place in the sorted order
  int first_row = 0;                // this rank's first row record
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::SparseMatrix<double> lower, full;    // the regularised matrix: lower triangle; all (LU)
  PatternFactor factors[kKeptPatterns];
  PatternFactor *factor = nullptr;    // the one of the current pattern
  std::uint64_t uses = 0;
  // a pivoting LU if the LDL^T does not converge
  Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu;
  Eigen::VectorXd rhs, solution, best, residual, correction, product, weight, delta;
  std::vector<double> gains;    // per atom: W (xx yy zz xy xz yz), the norm's weights
  int natoms = 0, nrows = 0;

  // The key of the row in place r of the sorted order.
  RowKey row_key_of(int r) const
  {
    return row_key(&rows[(size_t) row_order[r] * RowRecord::kWidth]);
  }
  int index_of(double id) const
  {
    auto it = std::lower_bound(ids.begin(), ids.end(), id);
    return (it != ids.end() && *it == id) ? (int) (it - ids.begin()) : -1;
  }
  bool assemble();
  double solve(double tol, int &passes);

  double memory_usage() const
  {
    double bytes = 0.0;
    for (const std::vector<double> *a : {&mine, &atoms, &couplings, &rows, &ids, &gains})
      bytes += (double) a->capacity() * sizeof(double);
    bytes += (double) (atom_order.capacity() + coupling_order.capacity() + row_order.capacity() +
                       slots.capacity()) *
             sizeof(int);
    bytes += (double) entries.capacity() * sizeof(Eigen::Triplet<double>);
    bytes += (double) (lower.nonZeros() + full.nonZeros()) * (sizeof(double) + sizeof(int));
    for (const PatternFactor &f : factors) {
      bytes += (double) (f.outer.capacity() + f.inner.capacity()) * sizeof(int);
      if (f.analysed)    // L (values and row indices); per unknown D, the ordering, the tree
        bytes += (double) f.ldlt.matrixL().nestedExpression().nonZeros() *
                     (sizeof(double) + sizeof(int)) +
                 (double) f.outer.size() * (sizeof(double) + 5 * sizeof(int));
    }
    return bytes;
  }
};

StepSolver::StepSolver() = default;
StepSolver::~StepSolver() = default;

double StepSolver::direct_memory_usage() const
{
  return direct_ ? direct_->memory_usage() : 0.0;
}

// Gathers this rank's records of one kind (`count` records of `width`) into `all`, sorted by
// `less` into `order`; returns the index of this rank's first record in `all`.
template <class Less>
static int gather_sorted(SolverHost &host, std::vector<double> &mine, std::vector<double> &all,
                         int width, std::vector<int> &order, Less less)
{
  const int first = (int) (host.gather(mine, all) / width);
  const int count = (int) (all.size() / width);
  order.resize(count);
  for (int k = 0; k < count; k++) order[k] = k;
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return less(&all[(size_t) a * width], &all[(size_t) b * width]); });
  return first;
}

bool StepSolver::direct(SolverHost &host)
{
  if (!tag) return false;
  if (!direct_) direct_ = std::make_unique<DirectSystem>();
  DirectSystem &s = *direct_;
  gather_direct(host);
  // (a row or partner that cannot be placed: cannot happen, but then MINRES, on every rank alike)
  if (!s.assemble()) return false;
  const double least = s.solve(tol, iterations);
  if (!std::isfinite(least)) return false;
  residual = least;
  return scatter_direct(host);
}

// This rank's records of the system atoms, couplings and active rows, gathered from every rank
// and put in the order of the IDs.
void StepSolver::gather_direct(SolverHost &host)
{
  DirectSystem &s = *direct_;
  const std::vector<ExponentialStep> &steps = *steps_;
  const std::vector<Contact> &contacts = *contacts_;
  const int ncontacts = (int) contacts.size();
  s.mine.clear();
  for (int i : system_) {
    const double e[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    double inverse[3][3], gain[3][3], sym[6];
    for (int d = 0; d < 3; d++) {
      steps[i].apply_inverse_gain(e[d], inverse[d]);
      steps[i].apply_gain(e[d], gain[d]);
    }
    s.mine.push_back((double) tag[i]);
    for (int d = 0; d < 3; d++) s.mine.push_back(b_.v[3 * i + d]);
    sym_of(inverse, sym);
    s.mine.insert(s.mine.end(), sym, sym + 6);
    sym_of(gain, sym);
    s.mine.insert(s.mine.end(), sym, sym + 6);
  }
  const int aw = AtomRecord::kWidth;
  gather_sorted(host, s.mine, s.atoms, aw, s.atom_order, [](const double *a, const double *b) {
    return a[AtomRecord::kId] < b[AtomRecord::kId];
  });
  s.natoms = (int) s.atom_order.size();
  s.ids.resize(s.natoms);
  for (int a = 0; a < s.natoms; a++)
    s.ids[a] = s.atoms[(size_t) s.atom_order[a] * aw + AtomRecord::kId];

  s.mine.clear();
  for (const Coupling &c : *couplings_) {
    if (tag[c.i] < tag[c.j]) continue;    // the lower triangle's side (an image of itself: both)
    const double rec[CouplingRecord::kWidth] = {
        (double) tag[c.i], (double) tag[c.j], c.beta, c.n[0], c.n[1], c.n[2]};
    s.mine.insert(s.mine.end(), rec, rec + CouplingRecord::kWidth);
  }
  const int cw = CouplingRecord::kWidth;
  gather_sorted(host, s.mine, s.couplings, cw, s.coupling_order,
                [](const double *a, const double *b) {
                  return std::lexicographical_compare(a, a + CouplingRecord::kWidth, b,
                                                      b + CouplingRecord::kWidth);
                });

  s.mine.clear();
  for (int k : active_) {
    const Contact &c = contacts[contact_of(k)];
    if (c.mirror) continue;
    const int row = (k < ncontacts) ? 0 : 1 + (k - ncontacts) % 2;
    const double *dir = (row == 0) ? c.n : c.t[row - 1];
    const double rec[RowRecord::kWidth] = {(double) tag[c.i],
                                           c.kind == ContactKind::Wall ? 0.0 : (double) tag[c.j],
                                           kind_code(c.kind),
                                           (double) row,
                                           dir[0],
                                           dir[1],
                                           dir[2],
                                           b_.l[k],
                                           precond_[k]};
    s.mine.insert(s.mine.end(), rec, rec + RowRecord::kWidth);
  }
  const int rw = RowRecord::kWidth;
  s.first_row =
      gather_sorted(host, s.mine, s.rows, rw, s.row_order,
                    [](const double *a, const double *b) { return row_key(a) < row_key(b); });
  s.nrows = (int) s.row_order.size();
  s.row_position.resize(s.nrows);
  for (int r = 0; r < s.nrows; r++) s.row_position[s.row_order[r]] = r;
}

// The lower triangle of the matrix [K -J^T; -J -delta] from the records (K: W^-1 on the diagonal
// blocks, -beta n n^T off them; delta = 1e-10 J W J^T regularises the rows, which are dependent
// in a redundant network), its right-hand side and the weights of the preconditioner's norm (W;
// 1 / J W J^T). False if a row or partner cannot be placed.
bool DirectSystem::assemble()
{
  const int aw = AtomRecord::kWidth, cw = CouplingRecord::kWidth, rw = RowRecord::kWidth;
  // (two rows of one key could not be told apart)
  for (int r = 1; r < nrows; r++)
    if (row_key_of(r - 1) == row_key_of(r)) return false;
  const int nv = 3 * natoms, n = nv + nrows;
  entries.clear();
  rhs.resize(n);
  weight.resize(n);    // the rows' (the atoms' are their gains W)
  delta.resize(n);
  gains.resize(6 * (size_t) natoms);
  for (int a = 0; a < natoms; a++) {
    const double *rec = &atoms[(size_t) atom_order[a] * aw];
    const double *inv = rec + AtomRecord::kInverseGain;
    for (int d = 0; d < 3; d++) rhs[3 * a + d] = rec[AtomRecord::kRhs + d], delta[3 * a + d] = 0.0;
    const int ij[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 0}, {2, 0}, {2, 1}};
    for (int m = 0; m < 6; m++) entries.emplace_back(3 * a + ij[m][0], 3 * a + ij[m][1], inv[m]);
    std::copy(rec + AtomRecord::kGain, rec + AtomRecord::kGain + 6, &gains[6 * (size_t) a]);
  }
  for (int k : coupling_order) {
    const double *rec = &couplings[(size_t) k * cw];
    const double *n = rec + CouplingRecord::kNormal;
    // (a >= b: IDs sorted)
    const int a = index_of(rec[CouplingRecord::kIdI]), b = index_of(rec[CouplingRecord::kIdJ]);
    if (a < 0 || b < 0) return false;    // (a partner outside the system: cannot happen)
    for (int d = 0; d < 3; d++)
      for (int e = 0; e < 3; e++)
        if (a != b || e <= d)    // (an image of itself: the lower half of its diagonal block)
          entries.emplace_back(3 * a + d, 3 * b + e, -rec[CouplingRecord::kBeta] * n[d] * n[e]);
  }
  for (int r = 0; r < nrows; r++) {
    const double *rec = &rows[(size_t) row_order[r] * rw];
    const double *dir = rec + RowRecord::kDirection;
    const int a = index_of(rec[RowRecord::kIdI]);
    const bool pair = rec[RowRecord::kKind] == kind_code(ContactKind::Pair);
    const int b = pair ? index_of(rec[RowRecord::kIdJ]) : -1;
    if (a < 0 || (pair && b < 0)) return false;
    for (int d = 0; d < 3; d++) {
      entries.emplace_back(nv + r, 3 * a + d, -dir[d]);
      if (b >= 0) entries.emplace_back(nv + r, 3 * b + d, dir[d]);
    }
    rhs[nv + r] = rec[RowRecord::kRhs];
    weight[nv + r] = rec[RowRecord::kWeight];
    delta[nv + r] = weight[nv + r] > 0.0 ? kRegularisation / weight[nv + r] : 0.0;
    entries.emplace_back(nv + r, nv + r, -delta[nv + r]);
  }
  lower.resize(n, n);
  lower.setFromTriplets(entries.begin(), entries.end());
  factor = nullptr;
  for (PatternFactor &f : factors)
    if (f.matches(lower)) factor = &f;
  if (!factor) {
    factor = &factors[0];
    for (PatternFactor &f : factors)
      if (f.last_use < factor->last_use) factor = &f;
    factor->outer.assign(lower.outerIndexPtr(), lower.outerIndexPtr() + n + 1);
    factor->inner.assign(lower.innerIndexPtr(), lower.innerIndexPtr() + lower.nonZeros());
    factor->analysed = false;
  }
  factor->last_use = ++uses;
  return true;
}

// Factorises the regularised matrix and solves, refined against the matrix itself; the relative
// residual in the preconditioner's norm (HUGE_VAL: not solved), the solution in `best`.
double DirectSystem::solve(double tol, int &passes)
{
  const int nv = 3 * natoms;
  // the matrix itself: the regularised one plus delta on the rows' diagonal
  auto apply_matrix = [&](const Eigen::VectorXd &x, Eigen::VectorXd &out) {
    out = lower.selfadjointView<Eigen::Lower>() * x;
    out += delta.cwiseProduct(x);
  };
  // The preconditioner's norm of a vector of the system (the norm MINRES reports).
  auto norm = [&](const Eigen::VectorXd &v) {
    double sum = 0.0;
    for (int a = 0; a < natoms; a++) {
      double mv[3];
      apply_sym(&gains[6 * (size_t) a], &v[3 * a], mv);
      sum += v[3 * a] * mv[0] + v[3 * a + 1] * mv[1] + v[3 * a + 2] * mv[2];
    }
    for (int r = 0; r < nrows; r++) sum += v[nv + r] * v[nv + r] * weight[nv + r];
    return std::sqrt(std::max(sum, 0.0));
  };

  const double bnorm = norm(rhs);
  auto relative = [&](const Eigen::VectorXd &r) { return (bnorm > 0.0) ? norm(r) / bnorm : 0.0; };
  // Solves with a factorisation of the regularised matrix, refined against the matrix itself: a
  // redundant network's dependent rows leave a residual that refinement cannot reduce (then the
  // least is kept); the others converge in a pass or two. Returns the relative residual.
  auto refined = [&](auto &factor) {
    solution = factor.solve(rhs);
    apply_matrix(solution, product);
    residual = rhs - product;
    double least = relative(residual);
    best = solution;
    for (int pass = 0; pass < 8 && least > tol && std::isfinite(least); pass++) {
      correction = factor.solve(residual);
      solution += correction;
      apply_matrix(solution, product);
      residual = rhs - product;
      const double res = relative(residual), previous = least;
      passes++;
      if (res < least) least = res, best = solution;
      if (!(res < 0.5 * previous)) break;    // no longer falling
    }
    return std::isfinite(least) ? least : HUGE_VAL;
  };
  // The LDL^T needs no pivoting on a quasi-definite matrix (K positive definite, the rows'
  // diagonal negative); the LU is the fallback for a factorisation that loses its accuracy.
  double least = HUGE_VAL;
  auto &ldlt = factor->ldlt;
  if (!factor->analysed) {
    ldlt.analyzePattern(lower);
    factor->analysed = ldlt.info() == Eigen::Success;
  }
  if (factor->analysed) ldlt.factorize(lower);
  if (factor->analysed && ldlt.info() == Eigen::Success) least = refined(ldlt);
  if (!(least <= std::sqrt(tol))) {
    const Eigen::VectorXd kept = best;
    full = lower.selfadjointView<Eigen::Lower>();
    lu.analyzePattern(full);
    lu.factorize(full);
    const double was = least;
    if (lu.info() == Eigen::Success) least = std::min(least, refined(lu));
    if (least == was && std::isfinite(was)) best = kept;
  }
  return std::isfinite(least) ? least : HUGE_VAL;
}

// This rank's entries of the solution; false (on every rank) if a row of some rank is not found.
bool StepSolver::scatter_direct(SolverHost &host)
{
  DirectSystem &s = *direct_;
  const std::vector<Contact> &contacts = *contacts_;
  const int ncontacts = (int) contacts.size(), nv = 3 * s.natoms;
  s.slots.clear();
  double missing = 0.0;
  int own = s.first_row;    // this rank's rows, in the order gather_direct() wrote them
  for (int k : active_) {
    const Contact &c = contacts[contact_of(k)];
    if (!c.mirror) {
      s.slots.push_back(nv + s.row_position[own++]);
      continue;
    }
    // a mirror (always a pair): its twin's row, by the reversed IDs and the negated direction
    const int row = (k < ncontacts) ? 0 : 1 + (k - ncontacts) % 2;
    const double *dir = (row == 0) ? c.n : c.t[row - 1];
    const RowKey key((double) tag[c.j], (double) tag[c.i], kind_code(c.kind), (double) row, -dir[0],
                     -dir[1], -dir[2]);
    auto it = std::lower_bound(s.row_order.begin(), s.row_order.end(), key,
                               [&](int rec, const RowKey &k) {
                                 return row_key(&s.rows[(size_t) rec * RowRecord::kWidth]) < k;
                               });
    const bool found =
        it != s.row_order.end() && row_key(&s.rows[(size_t) *it * RowRecord::kWidth]) == key;
    s.slots.push_back(found ? nv + (int) (it - s.row_order.begin()) : -1);
    missing += found ? 0.0 : 1.0;
  }
  host.sum(&missing, 1);
  if (missing > 0.0) return false;
  for (int i : system_) {
    const int a = s.index_of((double) tag[i]);
    for (int d = 0; d < 3; d++) x_.v[3 * i + d] = s.best[3 * a + d];
  }
  for (size_t m = 0; m < active_.size(); m++) x_.l[active_[m]] = s.best[s.slots[m]];
  return true;
}

}    // namespace epd
