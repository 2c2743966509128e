// The small-size operations and the block-dense linear solver of
// sundials_raii.h.
#include "sundials_raii.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <utility>

namespace hsd::internal {

std::string CvodeFlagName(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string result = name != nullptr ? name : "CV_UNKNOWN";
  std::free(name);  // CVodeGetReturnFlagName allocates
  return result;
}

}  // namespace hsd::internal

namespace hsd::internal {
namespace {

// Plain loops for the vector operations CVODES calls in every step. The
// serial N_Vector's versions branch on special coefficients and dispatch
// through helpers, which dominates the cost for the 4- and 6-element states
// of this model (measured: a quarter of all instructions of a simulation).
// N is the length known at compile time (the loops unroll fully), or 0 for
// a length read from the vector (at most kMaxSmall). Every operation does
// the same floating-point operations in the same order as the serial
// N_Vector and as SUNDIALS' fallbacks for the fused operations, so results
// are bit for bit the same, only cheaper.
constexpr sunindextype kMaxSmall = 64;

template <int N>
struct SmallVectorOps {
  static sunindextype Length(N_Vector v) {
    if constexpr (N > 0) {
      return N;
    } else {
      return NV_LENGTH_S(v);
    }
  }

  // z may alias x or y; each element depends on its own index only.
  static void LinearSum(realtype a, N_Vector x, realtype b, N_Vector y,
                        N_Vector z) {
    const sunindextype n = Length(x);
    const realtype* xd = NV_DATA_S(x);
    const realtype* yd = NV_DATA_S(y);
    realtype* zd = NV_DATA_S(z);
    if constexpr (N > 0) {
      // All loads before all stores: with the aliasing known to be
      // harmless, the compiler vectorises the fixed-length loop.
      realtype r[N];
      for (int i = 0; i < N; ++i) r[i] = a * xd[i] + b * yd[i];
      for (int i = 0; i < N; ++i) zd[i] = r[i];
    } else {
      for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
    }
  }

  static void Scale(realtype c, N_Vector x, N_Vector z) {
    const sunindextype n = Length(x);
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
  }

  static void Const(realtype c, N_Vector z) {
    const sunindextype n = Length(z);
    realtype* zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = c;
  }

  static void Abs(N_Vector x, N_Vector z) {
    const sunindextype n = Length(x);
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]);
  }

  static void Inv(N_Vector x, N_Vector z) {
    const sunindextype n = Length(x);
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
  }

  static realtype Min(N_Vector x) {
    const sunindextype n = Length(x);
    const realtype* xd = NV_DATA_S(x);
    realtype m = xd[0];
    for (sunindextype i = 1; i < n; ++i) m = xd[i] < m ? xd[i] : m;
    return m;
  }

  // The sum runs in index order, as in the serial N_Vector.
  static realtype WrmsNorm(N_Vector x, N_Vector w) {
    const sunindextype n = Length(x);
    const realtype* xd = NV_DATA_S(x);
    const realtype* wd = NV_DATA_S(w);
    realtype sum = 0;
    for (sunindextype i = 0; i < n; ++i) {
      const realtype v = xd[i] * wd[i];
      sum += v * v;
    }
    return std::sqrt(sum / static_cast<realtype>(n));
  }

  // z = sum_k c_k x_k, accumulated in k order as SUNDIALS' fallback (a
  // scale, then one linear sum per further vector) does. z may alias any
  // x_k, so the sum goes into a local copy first.
  static int LinearCombination(int nv, realtype* c, N_Vector* x, N_Vector z) {
    const sunindextype n = Length(z);
    realtype* zd = NV_DATA_S(z);
    realtype acc[N > 0 ? N : kMaxSmall];
    const realtype* x0 = NV_DATA_S(x[0]);
    for (sunindextype i = 0; i < n; ++i) acc[i] = c[0] * x0[i];
    for (int k = 1; k < nv; ++k) {
      const realtype* xd = NV_DATA_S(x[k]);
      for (sunindextype i = 0; i < n; ++i) acc[i] = c[k] * xd[i] + acc[i];
    }
    for (sunindextype i = 0; i < n; ++i) zd[i] = acc[i];
    return 0;
  }

  // z_k = a_k x + y_k, one vector after the other as in the fallback.
  static int ScaleAddMulti(int nv, realtype* a, N_Vector x, N_Vector* y,
                           N_Vector* z) {
    for (int k = 0; k < nv; ++k) LinearSum(a[k], x, 1.0, y[k], z[k]);
    return 0;
  }

  static int ScaleVectorArray(int nv, realtype* c, N_Vector* x, N_Vector* z) {
    for (int k = 0; k < nv; ++k) Scale(c[k], x[k], z[k]);
    return 0;
  }

  static void Install(N_Vector v) {
    N_Vector_Ops ops = v->ops;
    ops->nvlinearsum = LinearSum;
    ops->nvscale = Scale;
    ops->nvconst = Const;
    ops->nvabs = Abs;
    ops->nvinv = Inv;
    ops->nvmin = Min;
    ops->nvwrmsnorm = WrmsNorm;
    ops->nvlinearcombination = LinearCombination;
    ops->nvscaleaddmulti = ScaleAddMulti;
    ops->nvscalevectorarray = ScaleVectorArray;
  }
};

// Dense matrix operations CVODES' linear solver interface calls at every
// Newton matrix update (copy the saved Jacobian, scale and add the
// identity). The generic dense versions index through column pointers one
// element at a time (measured: about 1300 instructions per call at n = 6).
// The results are the same: c a_ij, plus exactly 1 on the diagonal.
SUNMatrix SmallMatClone(SUNMatrix a);

int SmallMatZero(SUNMatrix a) {
  realtype* d = SM_DATA_D(a);
  const sunindextype len = SM_LDATA_D(a);
  for (sunindextype k = 0; k < len; ++k) d[k] = 0.0;
  return SUNMAT_SUCCESS;
}

int SmallMatCopy(SUNMatrix a, SUNMatrix b) {
  if (SUNMatGetID(b) != SUNMATRIX_DENSE || SM_ROWS_D(a) != SM_ROWS_D(b) ||
      SM_COLUMNS_D(a) != SM_COLUMNS_D(b)) {
    return SUNMAT_ILL_INPUT;
  }
  const realtype* src = SM_DATA_D(a);
  realtype* dst = SM_DATA_D(b);
  const sunindextype len = SM_LDATA_D(a);
  for (sunindextype k = 0; k < len; ++k) dst[k] = src[k];
  return SUNMAT_SUCCESS;
}

int SmallMatScaleAddI(realtype c, SUNMatrix a) {
  realtype* d = SM_DATA_D(a);
  const sunindextype rows = SM_ROWS_D(a);
  const sunindextype len = SM_LDATA_D(a);
  for (sunindextype k = 0; k < len; ++k) d[k] *= c;
  const sunindextype diag = std::min(rows, SM_COLUMNS_D(a));
  for (sunindextype j = 0; j < diag; ++j) d[j * rows + j] += 1.0;
  return SUNMAT_SUCCESS;
}

void InstallSmallMatrixOps(SUNMatrix a) {
  a->ops->clone = SmallMatClone;
  a->ops->zero = SmallMatZero;
  a->ops->copy = SmallMatCopy;
  a->ops->scaleaddi = SmallMatScaleAddI;
}

// CVODES clones the matrix to keep the saved Jacobian; the clone gets the
// same operations.
SUNMatrix SmallMatClone(SUNMatrix a) {
  SUNMatrix b = SUNMatClone_Dense(a);
  if (b != nullptr) InstallSmallMatrixOps(b);
  return b;
}

}  // namespace

void UseSmallVectorOps(N_Vector v) {
  switch (NV_LENGTH_S(v)) {
    case 4:
      SmallVectorOps<4>::Install(v);
      return;
    case 6:
      SmallVectorOps<6>::Install(v);
      return;
    default:
      if (NV_LENGTH_S(v) >= 1 && NV_LENGTH_S(v) <= kMaxSmall) {
        SmallVectorOps<0>::Install(v);
      }
  }
}

void UseSmallMatrixOps(SUNMatrix a) {
  if (SUNMatGetID(a) == SUNMATRIX_DENSE) InstallSmallMatrixOps(a);
}

}  // namespace hsd::internal

namespace hsd::internal {
namespace {

struct BlockDenseContent {
  sunindextype n = 0;  // block size
  sunindextype pivots[BlockDenseLinearSolver::kMaxBlock] = {};
  sunindextype last_flag = 0;
};

BlockDenseContent* Content(SUNLinearSolver s) {
  return static_cast<BlockDenseContent*>(s->content);
}

SUNLinearSolver_Type BlockGetType(SUNLinearSolver) {
  return SUNLINEARSOLVER_DIRECT;
}
SUNLinearSolver_ID BlockGetId(SUNLinearSolver) {
  return SUNLINEARSOLVER_CUSTOM;
}
int BlockInitialize(SUNLinearSolver s) {
  Content(s)->last_flag = 0;
  return SUNLS_SUCCESS;
}

// In-place LU with partial pivoting of the column-major n x n matrix d.
// N is n known at compile time (the loops unroll), or 0 for any n.
template <int N>
int LuFactor(sunindextype n_runtime, realtype* d, sunindextype* pivots,
             sunindextype* last_flag) {
  const sunindextype n = N > 0 ? N : n_runtime;
  auto at = [d, n](sunindextype i, sunindextype j) -> realtype& {
    return d[j * n + i];
  };
  for (sunindextype k = 0; k < n; ++k) {
    sunindextype p = k;
    realtype best = std::abs(at(k, k));
    for (sunindextype i = k + 1; i < n; ++i) {
      if (std::abs(at(i, k)) > best) best = std::abs(at(i, k)), p = i;
    }
    pivots[k] = p;
    if (best == 0) {
      *last_flag = k + 1;
      return SUNLS_LUFACT_FAIL;  // recoverable: CVODES retries
    }
    if (p != k) {
      for (sunindextype j = 0; j < n; ++j) std::swap(at(k, j), at(p, j));
    }
    const realtype inv = 1.0 / at(k, k);
    for (sunindextype i = k + 1; i < n; ++i) {
      const realtype l = at(i, k) * inv;
      at(i, k) = l;
      for (sunindextype j = k + 1; j < n; ++j) at(i, j) -= l * at(k, j);
    }
  }
  *last_flag = 0;
  return SUNLS_SUCCESS;
}

// Solves in place, with the factors of LuFactor, each n-element block of
// the len elements of x.
template <int N>
void LuSolveBlocks(sunindextype n_runtime, const realtype* d,
                   const sunindextype* pivots, realtype* x, sunindextype len) {
  const sunindextype n = N > 0 ? N : n_runtime;
  for (realtype* xd = x; xd < x + len; xd += n) {
    for (sunindextype k = 0; k < n; ++k) {
      if (pivots[k] != k) std::swap(xd[k], xd[pivots[k]]);
    }
    for (sunindextype i = 1; i < n; ++i) {
      for (sunindextype j = 0; j < i; ++j) xd[i] -= d[j * n + i] * xd[j];
    }
    for (sunindextype i = n - 1; i >= 0; --i) {
      for (sunindextype j = i + 1; j < n; ++j) xd[i] -= d[j * n + i] * xd[j];
      xd[i] /= d[i * n + i];
    }
  }
}

int BlockSetup(SUNLinearSolver s, SUNMatrix a) {
  BlockDenseContent* c = Content(s);
  realtype* d = SM_DATA_D(a);
  switch (c->n) {
    case 4:
      return LuFactor<4>(4, d, c->pivots, &c->last_flag);
    case 6:
      return LuFactor<6>(6, d, c->pivots, &c->last_flag);
    default:
      return LuFactor<0>(c->n, d, c->pivots, &c->last_flag);
  }
}

// x and b may be the same vector.
int BlockSolve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b,
               realtype) {
  BlockDenseContent* c = Content(s);
  const realtype* d = SM_DATA_D(a);
  const sunindextype len = NV_LENGTH_S(x);
  realtype* xd = NV_DATA_S(x);
  const realtype* bd = NV_DATA_S(b);
  if (xd != bd) std::copy(bd, bd + len, xd);
  switch (c->n) {
    case 4:
      LuSolveBlocks<4>(4, d, c->pivots, xd, len);
      break;
    case 6:
      LuSolveBlocks<6>(6, d, c->pivots, xd, len);
      break;
    default:
      LuSolveBlocks<0>(c->n, d, c->pivots, xd, len);
  }
  c->last_flag = 0;
  return SUNLS_SUCCESS;
}

sunindextype BlockLastFlag(SUNLinearSolver s) { return Content(s)->last_flag; }

int BlockFree(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete Content(s);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

BlockDenseLinearSolver::BlockDenseLinearSolver(sunindextype n, SUNContext ctx)
    : ls_(SUNLinSolNewEmpty(ctx)) {
  if (ls_ == nullptr || n < 1 || n > kMaxBlock) {
    if (ls_ != nullptr) SUNLinSolFreeEmpty(ls_);
    throw std::runtime_error("BlockDenseLinearSolver: bad size or no memory");
  }
  ls_->ops->gettype = BlockGetType;
  ls_->ops->getid = BlockGetId;
  ls_->ops->initialize = BlockInitialize;
  ls_->ops->setup = BlockSetup;
  ls_->ops->solve = BlockSolve;
  ls_->ops->lastflag = BlockLastFlag;
  ls_->ops->free = BlockFree;
  auto* content = new BlockDenseContent;
  content->n = n;
  ls_->content = content;
}

BlockDenseLinearSolver::~BlockDenseLinearSolver() { SUNLinSolFree(ls_); }

}  // namespace hsd::internal
