#pragma once
// RAII owners of the SUNDIALS objects one CVODE integration needs, and flag checking.
#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>

#include <memory>
#include <string>

#include "gearcore/sundials_compat.hpp"

namespace gearcore {

struct NVectorDeleter { void operator()(N_Vector v) const { if (v) N_VDestroy(v); } };
struct MatrixDeleter { void operator()(SUNMatrix m) const { if (m) SUNMatDestroy(m); } };
struct LinearSolverDeleter { void operator()(SUNLinearSolver s) const { if (s) SUNLinSolFree(s); } };
struct NonlinearSolverDeleter { void operator()(SUNNonlinearSolver s) const { if (s) SUNNonlinSolFree(s); } };
struct CvodeMemDeleter { void operator()(void* m) const { if (m) CVodeFree(&m); } };

using NVectorPtr = std::unique_ptr<std::remove_pointer_t<N_Vector>, NVectorDeleter>;
using MatrixPtr = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixDeleter>;
using LinearSolverPtr = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinearSolverDeleter>;
using NonlinearSolverPtr = std::unique_ptr<std::remove_pointer_t<SUNNonlinearSolver>, NonlinearSolverDeleter>;
using CvodeMemPtr = std::unique_ptr<void, CvodeMemDeleter>;

// Throws SolverError "CALL failed with FLAG_NAME at t = ... s: last SUNDIALS message" if flag < 0.
void check_cvode_flag(int flag, const char* call, double time_s, const compat::ErrorSink* sink = nullptr);
// Throws if a constructor returned null.
void check_created(const void* ptr, const char* call);

}  // namespace gearcore
