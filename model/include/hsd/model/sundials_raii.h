// Owners for SUNDIALS objects: every context, vector, matrix, linear solver
// and integrator memory the toolkit creates is freed by one of these.
#ifndef HSD_MODEL_SUNDIALS_RAII_H_
#define HSD_MODEL_SUNDIALS_RAII_H_

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <stdexcept>
#include <string>

namespace hsd::sundials {

class Context {
 public:
  Context() {
    if (SUNContext_Create(nullptr, &ctx_) != 0 || ctx_ == nullptr) {
      throw std::runtime_error("SUNContext_Create failed");
    }
  }
  ~Context() { SUNContext_Free(&ctx_); }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  SUNContext get() const { return ctx_; }

 private:
  SUNContext ctx_ = nullptr;
};

class Vector {
 public:
  Vector(sunindextype n, SUNContext ctx) : v_(N_VNew_Serial(n, ctx)) {
    if (v_ == nullptr) throw std::runtime_error("N_VNew_Serial failed");
  }
  ~Vector() { N_VDestroy(v_); }
  Vector(const Vector&) = delete;
  Vector& operator=(const Vector&) = delete;
  N_Vector get() const { return v_; }
  realtype* data() const { return N_VGetArrayPointer(v_); }

 private:
  N_Vector v_;
};

// An array of n vectors (for sensitivities).
class VectorArray {
 public:
  VectorArray(int count, const Vector& like)
      : v_(count > 0 ? N_VCloneVectorArray(count, like.get()) : nullptr),
        count_(count) {
    if (count > 0 && v_ == nullptr) {
      throw std::runtime_error("N_VCloneVectorArray failed");
    }
  }
  ~VectorArray() {
    if (v_ != nullptr) N_VDestroyVectorArray(v_, count_);
  }
  VectorArray(const VectorArray&) = delete;
  VectorArray& operator=(const VectorArray&) = delete;
  N_Vector* get() const { return v_; }
  realtype* data(int i) const { return N_VGetArrayPointer(v_[i]); }
  int size() const { return count_; }

 private:
  N_Vector* v_;
  int count_;
};

// Replaces the copy, zero and scale-add-identity operations of a dense
// matrix (and of its clones) with plain loops over the column-major data.
void UseSmallMatrixOps(SUNMatrix a);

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

class DenseLinearSolver {
 public:
  DenseLinearSolver(const Vector& y, const DenseMatrix& a, SUNContext ctx)
      : ls_(SUNLinSol_Dense(y.get(), a.get(), ctx)) {
    if (ls_ == nullptr) throw std::runtime_error("SUNLinSol_Dense failed");
  }
  ~DenseLinearSolver() { SUNLinSolFree(ls_); }
  DenseLinearSolver(const DenseLinearSolver&) = delete;
  DenseLinearSolver& operator=(const DenseLinearSolver&) = delete;
  SUNLinearSolver get() const { return ls_; }

 private:
  SUNLinearSolver ls_;
};

// A direct solver for dense systems of at most kMaxSize unknowns: LU with
// partial pivoting written out for the small sizes of this model. The
// generic SUNDIALS dense solver spends most of its time in loop overhead at
// n = 4..6 (measured: 900 instructions per solve, against about 150 here).
class SmallDenseLinearSolver {
 public:
  static constexpr int kMaxSize = 8;
  SmallDenseLinearSolver(sunindextype n, SUNContext ctx);
  ~SmallDenseLinearSolver();
  SmallDenseLinearSolver(const SmallDenseLinearSolver&) = delete;
  SmallDenseLinearSolver& operator=(const SmallDenseLinearSolver&) = delete;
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

// Replaces the operations CVODES calls in every step (linear sums, scaling,
// norms, the fused linear combination and scale-add) of a small serial
// vector (at most 64 elements) with plain loops, unrolled for 4 and 6
// elements; vectors cloned from it inherit them. Results are bit for bit
// those of the serial vector. Apply it to every vector CVODES is handed,
// including the output vector of CVodeGetDky.
void UseSmallVectorOps(N_Vector v);

// The symbolic name of a CVODES return flag ("CV_TOO_MUCH_WORK").
std::string FlagName(int flag);

// Throws std::runtime_error naming the call when a set-up call fails; these
// fail only on programming errors (bad arguments), never on user data.
void Check(int flag, const char* call);

}  // namespace hsd::sundials

#endif  // HSD_MODEL_SUNDIALS_RAII_H_
