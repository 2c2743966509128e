// Owners of the SUNDIALS objects behind CvodesDriver (context, serial
// vectors, dense matrix, linear solver, CVODES memory), and the small-size
// vector, matrix and linear-solver operations installed on them. Private to
// hsd_model: only cvodes_driver.cc creates these objects.
//
// Every replaced operation does the same floating-point operations in the
// same order as the SUNDIALS version it replaces, so results are bit for
// bit those of the serial N_Vector and the dense SUNMatrix; only the loop
// and dispatch overhead, which dominates at the 4..6 unknowns of this
// model, is gone.
#ifndef HSD_MODEL_SRC_SUNDIALS_RAII_H_
#define HSD_MODEL_SRC_SUNDIALS_RAII_H_

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <stdexcept>
#include <string>

namespace hsd::internal {

// The sole owner of a SUNDIALS object h, freed by Free(h); a null h is a
// failed creation, and the constructor throws "<what> failed".
template <typename H, void (*Free)(H&)>
class Owner {
 public:
  Owner(H h, const char* what) : h_(h) {
    if (h_ == nullptr) throw std::runtime_error(std::string(what) + " failed");
  }
  ~Owner() { Free(h_); }
  Owner(const Owner&) = delete;
  Owner& operator=(const Owner&) = delete;
  H get() const { return h_; }

 private:
  H h_;
};

inline SUNContext NewContext() {
  SUNContext ctx = nullptr;
  return SUNContext_Create(nullptr, &ctx) == 0 ? ctx : nullptr;
}
inline void FreeContext(SUNContext& ctx) { SUNContext_Free(&ctx); }
inline void FreeVector(N_Vector& v) { N_VDestroy(v); }
inline void FreeMatrix(SUNMatrix& m) { SUNMatDestroy(m); }
inline void FreeCvode(void*& mem) { CVodeFree(&mem); }

class SundialsContext : public Owner<SUNContext, FreeContext> {
 public:
  SundialsContext() : Owner(NewContext(), "SUNContext_Create") {}
};

// Replaces the operations CVODES calls in every step (linear sums, scaling,
// norms, the fused linear combination and scale-add) of a small serial
// vector (at most 64 elements) with plain loops, unrolled for 4 and 6
// elements; vectors cloned from it inherit them.
void UseSmallVectorOps(N_Vector v);

// A serial vector of n elements with the small-vector operations.
class SerialVector : public Owner<N_Vector, FreeVector> {
 public:
  SerialVector(sunindextype n, SUNContext ctx)
      : Owner(N_VNew_Serial(n, ctx), "N_VNew_Serial") {
    UseSmallVectorOps(get());
  }
  realtype* data() const { return NV_DATA_S(get()); }
};

// Replaces the copy, zero and scale-add-identity operations of a dense
// matrix (and of its clones) with plain loops over the column-major data.
void UseSmallMatrixOps(SUNMatrix a);

// An n x n dense matrix with the small-matrix operations.
class DenseMatrix : public Owner<SUNMatrix, FreeMatrix> {
 public:
  DenseMatrix(sunindextype n, SUNContext ctx)
      : Owner(SUNDenseMatrix(n, n, ctx), "SUNDenseMatrix") {
    UseSmallMatrixOps(get());
  }
};

// A direct solver of (I - gamma J) x = b for a block-diagonal J whose
// blocks all equal one n x n matrix (n <= kMaxBlock): CVODES hands it the
// n x n matrix, the solver factors it once (LU with partial pivoting,
// unrolled for n = 4 and 6) and applies the factors to each n-element
// block of b. A vector of n elements is the plain dense solve; the
// generic SUNDIALS dense solver spends most of its time in loop overhead at
// n = 4..6 (measured: 900 instructions per solve, against about 150 here).
class BlockDenseLinearSolver {
 public:
  static constexpr int kMaxBlock = 8;
  BlockDenseLinearSolver(sunindextype n, SUNContext ctx);
  ~BlockDenseLinearSolver();
  BlockDenseLinearSolver(const BlockDenseLinearSolver&) = delete;
  BlockDenseLinearSolver& operator=(const BlockDenseLinearSolver&) = delete;
  SUNLinearSolver get() const { return ls_; }

 private:
  SUNLinearSolver ls_;
};

class CvodeMemory : public Owner<void*, FreeCvode> {
 public:
  explicit CvodeMemory(SUNContext ctx)
      : Owner(CVodeCreate(CV_BDF, ctx), "CVodeCreate") {}
};

// The symbolic name of a CVODES return flag ("CV_TOO_MUCH_WORK").
std::string CvodeFlagName(int flag);

}  // namespace hsd::internal

#endif  // HSD_MODEL_SRC_SUNDIALS_RAII_H_
