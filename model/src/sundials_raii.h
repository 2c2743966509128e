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

class SundialsContext {
 public:
  SundialsContext() {
    if (SUNContext_Create(nullptr, &ctx_) != 0 || ctx_ == nullptr) {
      throw std::runtime_error("SUNContext_Create failed");
    }
  }
  ~SundialsContext() { SUNContext_Free(&ctx_); }
  SundialsContext(const SundialsContext&) = delete;
  SundialsContext& operator=(const SundialsContext&) = delete;
  SUNContext get() const { return ctx_; }

 private:
  SUNContext ctx_ = nullptr;
};

// Replaces the operations CVODES calls in every step (linear sums, scaling,
// norms, the fused linear combination and scale-add) of a small serial
// vector (at most 64 elements) with plain loops, unrolled for 4 and 6
// elements; vectors cloned from it inherit them.
void UseSmallVectorOps(N_Vector v);

// A serial vector of n elements with the small-vector operations.
class SerialVector {
 public:
  SerialVector(sunindextype n, SUNContext ctx) : v_(N_VNew_Serial(n, ctx)) {
    if (v_ == nullptr) throw std::runtime_error("N_VNew_Serial failed");
    UseSmallVectorOps(v_);
  }
  ~SerialVector() { N_VDestroy(v_); }
  SerialVector(const SerialVector&) = delete;
  SerialVector& operator=(const SerialVector&) = delete;
  N_Vector get() const { return v_; }
  realtype* data() const { return NV_DATA_S(v_); }

 private:
  N_Vector v_;
};

// Replaces the copy, zero and scale-add-identity operations of a dense
// matrix (and of its clones) with plain loops over the column-major data.
void UseSmallMatrixOps(SUNMatrix a);

// An n x n dense matrix with the small-matrix operations.
class DenseMatrix {
 public:
  DenseMatrix(sunindextype n, SUNContext ctx) : m_(SUNDenseMatrix(n, n, ctx)) {
    if (m_ == nullptr) throw std::runtime_error("SUNDenseMatrix failed");
    UseSmallMatrixOps(m_);
  }
  ~DenseMatrix() { SUNMatDestroy(m_); }
  DenseMatrix(const DenseMatrix&) = delete;
  DenseMatrix& operator=(const DenseMatrix&) = delete;
  SUNMatrix get() const { return m_; }

 private:
  SUNMatrix m_;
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

class CvodeMemory {
 public:
  explicit CvodeMemory(SUNContext ctx) : mem_(CVodeCreate(CV_BDF, ctx)) {
    if (mem_ == nullptr) throw std::runtime_error("CVodeCreate failed");
  }
  ~CvodeMemory() { CVodeFree(&mem_); }
  CvodeMemory(const CvodeMemory&) = delete;
  CvodeMemory& operator=(const CvodeMemory&) = delete;
  void* get() const { return mem_; }

 private:
  void* mem_;
};

// The symbolic name of a CVODES return flag ("CV_TOO_MUCH_WORK").
std::string CvodeFlagName(int flag);

}  // namespace hsd::internal

#endif  // HSD_MODEL_SRC_SUNDIALS_RAII_H_
