#include "hsd/model/sundials_raii.h"

#include <cmath>
#include <cstdlib>
#include <utility>

namespace hsd::sundials {

std::string FlagName(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string result = name != nullptr ? name : "CV_UNKNOWN";
  std::free(name);  // CVodeGetReturnFlagName allocates
  return result;
}

void Check(int flag, const char* call) {
  if (flag < 0) {
    throw std::runtime_error(std::string(call) + " failed with " +
                             FlagName(flag));
  }
}

}  // namespace hsd::sundials

namespace hsd::sundials {
namespace {

// Plain loops for the handful of vector operations CVODES calls most. The
// serial N_Vector's versions branch on special coefficients and dispatch
// through helpers, which dominates the cost for the 4- and 6-element states
// of this model (measured: a quarter of all instructions of a simulation).
void LinearSum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(x);
  const realtype* xd = NV_DATA_S(x);
  const realtype* yd = NV_DATA_S(y);
  realtype* zd = NV_DATA_S(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
}

void Scale(realtype c, N_Vector x, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(x);
  const realtype* xd = NV_DATA_S(x);
  realtype* zd = NV_DATA_S(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

realtype WrmsNorm(N_Vector x, N_Vector w) {
  const sunindextype n = NV_LENGTH_S(x);
  const realtype* xd = NV_DATA_S(x);
  const realtype* wd = NV_DATA_S(w);
  realtype sum = 0;
  for (sunindextype i = 0; i < n; ++i) {
    const realtype v = xd[i] * wd[i];
    sum += v * v;
  }
  return std::sqrt(sum / static_cast<realtype>(n));
}

int LinearCombination(int nv, realtype* c, N_Vector* x, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(z);
  realtype* zd = NV_DATA_S(z);
  // z may alias x[0]: accumulate into a local copy first.
  realtype acc[64];
  if (n > 64) return -1;
  for (sunindextype i = 0; i < n; ++i) acc[i] = c[0] * NV_DATA_S(x[0])[i];
  for (int k = 1; k < nv; ++k) {
    const realtype* xd = NV_DATA_S(x[k]);
    for (sunindextype i = 0; i < n; ++i) acc[i] += c[k] * xd[i];
  }
  for (sunindextype i = 0; i < n; ++i) zd[i] = acc[i];
  return 0;
}

int ScaleAddMulti(int nv, realtype* a, N_Vector x, N_Vector* y, N_Vector* z) {
  const sunindextype n = NV_LENGTH_S(x);
  const realtype* xd = NV_DATA_S(x);
  for (int k = 0; k < nv; ++k) {
    const realtype* yd = NV_DATA_S(y[k]);
    realtype* zd = NV_DATA_S(z[k]);
    for (sunindextype i = 0; i < n; ++i) zd[i] = a[k] * xd[i] + yd[i];
  }
  return 0;
}

}  // namespace

void UseSmallVectorOps(N_Vector v) {
  if (NV_LENGTH_S(v) > 64) return;
  v->ops->nvlinearsum = LinearSum;
  v->ops->nvscale = Scale;
  v->ops->nvwrmsnorm = WrmsNorm;
  if (v->ops->nvlinearcombination != nullptr) {
    v->ops->nvlinearcombination = LinearCombination;
  }
  if (v->ops->nvscaleaddmulti != nullptr) {
    v->ops->nvscaleaddmulti = ScaleAddMulti;
  }
}

}  // namespace hsd::sundials

namespace hsd::sundials {
namespace {

struct SmallDenseContent {
  sunindextype n = 0;
  sunindextype pivots[SmallDenseLinearSolver::kMaxSize] = {};
  sunindextype last_flag = 0;
};

SmallDenseContent* Content(SUNLinearSolver s) {
  return static_cast<SmallDenseContent*>(s->content);
}

SUNLinearSolver_Type SmallGetType(SUNLinearSolver) {
  return SUNLINEARSOLVER_DIRECT;
}
SUNLinearSolver_ID SmallGetId(SUNLinearSolver) {
  return SUNLINEARSOLVER_CUSTOM;
}
int SmallInitialize(SUNLinearSolver s) {
  Content(s)->last_flag = 0;
  return SUNLS_SUCCESS;
}

// In-place LU with partial pivoting of the column-major matrix A.
int SmallSetup(SUNLinearSolver s, SUNMatrix a) {
  SmallDenseContent* c = Content(s);
  const sunindextype n = c->n;
  realtype* d = SM_DATA_D(a);
  auto at = [d, n](sunindextype i, sunindextype j) -> realtype& {
    return d[j * n + i];
  };
  for (sunindextype k = 0; k < n; ++k) {
    sunindextype p = k;
    realtype best = std::abs(at(k, k));
    for (sunindextype i = k + 1; i < n; ++i) {
      if (std::abs(at(i, k)) > best) best = std::abs(at(i, k)), p = i;
    }
    c->pivots[k] = p;
    if (best == 0) {
      c->last_flag = k + 1;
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
  c->last_flag = 0;
  return SUNLS_SUCCESS;
}

int SmallSolve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b,
               realtype) {
  SmallDenseContent* c = Content(s);
  const sunindextype n = c->n;
  const realtype* d = SM_DATA_D(a);
  realtype* xd = NV_DATA_S(x);
  const realtype* bd = NV_DATA_S(b);
  for (sunindextype i = 0; i < n; ++i) xd[i] = bd[i];
  for (sunindextype k = 0; k < n; ++k) {
    if (c->pivots[k] != k) std::swap(xd[k], xd[c->pivots[k]]);
  }
  for (sunindextype i = 1; i < n; ++i) {
    for (sunindextype j = 0; j < i; ++j) xd[i] -= d[j * n + i] * xd[j];
  }
  for (sunindextype i = n - 1; i >= 0; --i) {
    for (sunindextype j = i + 1; j < n; ++j) xd[i] -= d[j * n + i] * xd[j];
    xd[i] /= d[i * n + i];
  }
  c->last_flag = 0;
  return SUNLS_SUCCESS;
}

sunindextype SmallLastFlag(SUNLinearSolver s) { return Content(s)->last_flag; }

int SmallFree(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete Content(s);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

SmallDenseLinearSolver::SmallDenseLinearSolver(sunindextype n, SUNContext ctx)
    : ls_(SUNLinSolNewEmpty(ctx)) {
  if (ls_ == nullptr || n < 1 || n > kMaxSize) {
    if (ls_ != nullptr) SUNLinSolFreeEmpty(ls_);
    throw std::runtime_error("SmallDenseLinearSolver: bad size or no memory");
  }
  ls_->ops->gettype = SmallGetType;
  ls_->ops->getid = SmallGetId;
  ls_->ops->initialize = SmallInitialize;
  ls_->ops->setup = SmallSetup;
  ls_->ops->solve = SmallSolve;
  ls_->ops->lastflag = SmallLastFlag;
  ls_->ops->free = SmallFree;
  auto* content = new SmallDenseContent;
  content->n = n;
  ls_->content = content;
}

SmallDenseLinearSolver::~SmallDenseLinearSolver() { SUNLinSolFree(ls_); }

}  // namespace hsd::sundials
