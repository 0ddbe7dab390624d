#include "pbm/cvode.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cstdlib>
#include <sstream>

#include "common/error.hpp"

namespace pulvis::pbm {

struct Cvode::Impl {
  Rhs rhs;
  Jacobian jac;
  std::string what;
  std::exception_ptr callback_error;
  std::string last_message;  // CVODE's own text for the last error (captured, not printed)
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  N_Vector constraints = nullptr;
  SUNMatrix mat = nullptr;
  SUNLinearSolver ls = nullptr;
  void* mem = nullptr;

  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (ls) SUNLinSolFree(ls);
    if (mat) SUNMatDestroy(mat);
    if (constraints) N_VDestroy(constraints);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }

  static int rhs_cb(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
    auto* self = static_cast<Impl*>(user);
    try {
      const auto n = static_cast<Eigen::Index>(N_VGetLength_Serial(y));
      Eigen::Map<const Eigen::VectorXd> ym(N_VGetArrayPointer_Serial(y), n);
      Eigen::Map<Eigen::VectorXd> yd(N_VGetArrayPointer_Serial(ydot), n);
      self->rhs(t, ym, yd);
      return 0;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;  // unrecoverable: CVode returns CV_RHSFUNC_FAIL and we rethrow
    }
  }

  static int jac_cb(sunrealtype t, N_Vector y, N_Vector, SUNMatrix jac, void* user, N_Vector,
                    N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user);
    try {
      const auto n = static_cast<Eigen::Index>(N_VGetLength_Serial(y));
      Eigen::Map<const Eigen::VectorXd> ym(N_VGetArrayPointer_Serial(y), n);
      // SUNDIALS dense matrices are column-major with leading dimension = rows.
      Eigen::Map<Eigen::MatrixXd> jm(SUNDenseMatrix_Data(jac), n, n);
      jm.setZero();
      self->jac(t, ym, jm);
      return 0;
    } catch (...) {
      self->callback_error = std::current_exception();
      return -1;
    }
  }

  static void err_cb(int, const char* module, const char* function, char* msg, void* user) {
    auto* self = static_cast<Impl*>(user);
    self->last_message = std::string(module ? module : "") + "::" + (function ? function : "") +
                         ": " + (msg ? msg : "");
  }
};

namespace {

// Forward-substitution linear solver for a lower-triangular SUNDenseMatrix (I - gamma J with a
// lower-triangular J). CVODE's direct interface forms the matrix; setup only checks the pivots.
SUNLinearSolver_Type lower_type(SUNLinearSolver) {
  return SUNLINEARSOLVER_DIRECT;
}
int lower_setup(SUNLinearSolver, SUNMatrix m) {
  const sunindextype n = SUNDenseMatrix_Columns(m);
  const sunrealtype* a = SUNDenseMatrix_Data(m);
  for (sunindextype j = 0; j < n; ++j)
    if (a[j + j * n] == 0.0) return 1;  // > 0: recoverable, CVODE retries with a smaller step
  return 0;
}
int lower_solve(SUNLinearSolver, SUNMatrix m, N_Vector x, N_Vector rhs, sunrealtype) {
  const sunindextype n = SUNDenseMatrix_Columns(m);
  const sunrealtype* a = SUNDenseMatrix_Data(m);
  sunrealtype* xv = N_VGetArrayPointer_Serial(x);
  const sunrealtype* bv = N_VGetArrayPointer_Serial(rhs);
  for (sunindextype i = 0; i < n; ++i) xv[i] = bv[i];
  for (sunindextype j = 0; j < n; ++j) {  // column-oriented: contiguous in column-major storage
    const sunrealtype* col = a + j * n;
    const sunrealtype xj = xv[j] / col[j];
    xv[j] = xj;
    for (sunindextype i = j + 1; i < n; ++i) xv[i] -= col[i] * xj;
  }
  return 0;
}
int lower_free(SUNLinearSolver s) {
  SUNLinSolFreeEmpty(s);
  return 0;
}
SUNLinearSolver make_lower_solver(SUNContext ctx) {
  SUNLinearSolver s = SUNLinSolNewEmpty(ctx);
  if (!s) return nullptr;
  s->ops->gettype = lower_type;
  s->ops->setup = lower_setup;
  s->ops->solve = lower_solve;
  s->ops->free = lower_free;
  return s;
}

std::string flag_name(int flag) {
  char* name = CVodeGetReturnFlagName(flag);  // malloc'd by CVODE
  std::string s = name ? name : "unknown";
  std::free(name);
  return s;
}
}  // namespace

void Cvode::check(int flag, const char* function) const {
  if (flag >= 0) return;
  if (impl_->callback_error) {
    std::exception_ptr e = impl_->callback_error;
    impl_->callback_error = nullptr;
    std::rethrow_exception(e);
  }
  std::ostringstream o;
  o << function << " failed with " << flag_name(flag) << " (" << flag << ") at t = " << t_
    << " s while integrating " << impl_->what;
  if (!impl_->last_message.empty()) o << " [" << impl_->last_message << "]";
  throw pulvis::RuntimeError(o.str());
}

Cvode::Cvode(const Eigen::VectorXd& y0, double t0, Rhs rhs, Jacobian jac, const SolverOptions& opts,
             std::string what, LinearSolver linear_solver)
    : impl_(std::make_unique<Impl>()), n_(static_cast<std::size_t>(y0.size())), t_(t0) {
  impl_->rhs = std::move(rhs);
  impl_->jac = std::move(jac);
  impl_->what = std::move(what);
  if (y0.size() == 0) throw std::invalid_argument("Cvode: empty state vector");
  if (!(opts.rtol > 0 && opts.atol > 0))
    throw std::invalid_argument("Cvode: rtol and atol must be > 0 (" + impl_->what + ")");
  if (opts.max_steps <= 0)
    throw std::invalid_argument("Cvode: max_steps must be > 0 (" + impl_->what + ")");
  auto need = [&](const void* p, const char* function) {
    if (!p)
      throw pulvis::RuntimeError(std::string(function) + " returned null (out of memory?) for " +
                                 impl_->what);
  };
  check(SUNContext_Create(nullptr, &impl_->ctx), "SUNContext_Create");
  const auto n = static_cast<sunindextype>(n_);
  impl_->y = N_VNew_Serial(n, impl_->ctx);
  need(impl_->y, "N_VNew_Serial");
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer_Serial(impl_->y), y0.size()) = y0;
  impl_->mat = SUNDenseMatrix(n, n, impl_->ctx);
  need(impl_->mat, "SUNDenseMatrix");
  if (linear_solver == LinearSolver::lower_triangular) {
    impl_->ls = make_lower_solver(impl_->ctx);
    need(impl_->ls, "SUNLinSolNewEmpty");
  } else {
    impl_->ls = SUNLinSol_Dense(impl_->y, impl_->mat, impl_->ctx);
    need(impl_->ls, "SUNLinSol_Dense");
  }
  impl_->mem = CVodeCreate(CV_BDF, impl_->ctx);
  need(impl_->mem, "CVodeCreate");
  check(CVodeSetErrHandlerFn(impl_->mem, &Impl::err_cb, impl_.get()), "CVodeSetErrHandlerFn");
  check(CVodeInit(impl_->mem, &Impl::rhs_cb, t0, impl_->y), "CVodeInit");
  check(CVodeSetUserData(impl_->mem, impl_.get()), "CVodeSetUserData");
  check(CVodeSStolerances(impl_->mem, opts.rtol, opts.atol), "CVodeSStolerances");
  check(CVodeSetLinearSolver(impl_->mem, impl_->ls, impl_->mat), "CVodeSetLinearSolver");
  check(CVodeSetJacFn(impl_->mem, &Impl::jac_cb), "CVodeSetJacFn");
  check(CVodeSetMaxNumSteps(impl_->mem, opts.max_steps), "CVodeSetMaxNumSteps");
}

Cvode::~Cvode() = default;

Eigen::VectorXd Cvode::advance_to(double t_out) {
  Eigen::Map<Eigen::VectorXd> y(N_VGetArrayPointer_Serial(impl_->y), static_cast<Eigen::Index>(n_));
  if (t_out < t_) {
    std::ostringstream o;
    o << "Cvode: output time " << t_out << " s is before the current time " << t_ << " s ("
      << impl_->what << ")";
    throw std::invalid_argument(o.str());
  }
  if (t_out == t_) return y;
  sunrealtype t_reached = t_;
  const int flag = CVode(impl_->mem, t_out, impl_->y, &t_reached, CV_NORMAL);
  check(flag, "CVode");
  t_ = t_out;
  return y;
}

void Cvode::reinit(double t0, const Eigen::VectorXd& y0) {
  if (static_cast<std::size_t>(y0.size()) != n_)
    throw std::invalid_argument("Cvode::reinit: state size changed (" + impl_->what + ")");
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer_Serial(impl_->y), y0.size()) = y0;
  t_ = t0;
  check(CVodeReInit(impl_->mem, t0, impl_->y), "CVodeReInit");
}

void Cvode::set_nonnegative() {
  if (!impl_->constraints) {
    impl_->constraints = N_VNew_Serial(static_cast<sunindextype>(n_), impl_->ctx);
    if (!impl_->constraints)
      throw pulvis::RuntimeError("N_VNew_Serial returned null for " + impl_->what);
  }
  N_VConst(1.0, impl_->constraints);  // 1: component >= 0
  check(CVodeSetConstraints(impl_->mem, impl_->constraints), "CVodeSetConstraints");
}

CvodeStats Cvode::stats() const {
  CvodeStats s;
  long v = 0;
  check(CVodeGetNumSteps(impl_->mem, &v), "CVodeGetNumSteps");
  s.steps = v;
  check(CVodeGetNumRhsEvals(impl_->mem, &v), "CVodeGetNumRhsEvals");
  s.rhs_evals = v;
  check(CVodeGetNumJacEvals(impl_->mem, &v), "CVodeGetNumJacEvals");
  s.jac_evals = v;
  check(CVodeGetNumErrTestFails(impl_->mem, &v), "CVodeGetNumErrTestFails");
  s.error_test_fails = v;
  check(CVodeGetNumNonlinSolvConvFails(impl_->mem, &v), "CVodeGetNumNonlinSolvConvFails");
  s.nonlinear_fails = v;
  return s;
}

}  // namespace pulvis::pbm
