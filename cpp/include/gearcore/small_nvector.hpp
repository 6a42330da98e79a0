#pragma once
// A serial N_Vector for the 2- and 4-element states of the gear pair (and those with their
// sensitivity matrices, 6 to 24 elements), with every operation as a
// fixed-length loop the compiler unrolls. CVODE spends most of its time in vector operations on
// these tiny states (bench/results.md); SUNDIALS' serial vector pays a length loop, special-case
// dispatch and, without fused operations, a chain of calls for every linear combination.
//
// The content has the serial layout (_N_VectorContent_Serial, data in the same allocation), so
// N_VGetArrayPointer, NV_DATA_S and the dense matrix and linear solver work on it unchanged, and
// the vector reports SUNDIALS_NVEC_SERIAL. Each operation rounds exactly as SUNDIALS' serial
// vector does (including its fall-backs for the fused and vector-array operations), so a
// simulation gives the same numbers with either vector.
#include <sundials/sundials_context.h>
#include <sundials/sundials_nvector.h>

namespace gearcore {

// True where make_small_vector has a fixed-size implementation (2 and 4, and 6, 8, 20 and 24: a
// state with its sensitivity matrix and a parameter's column).
bool small_vector_supported(int length);

// A new vector of `length` elements (uninitialised), with the fixed-size operations where
// small_vector_supported(length), else SUNDIALS' serial vector. Destroy with N_VDestroy.
// Returns NULL when out of memory.
N_Vector make_small_vector(int length, SUNContext ctx);

}  // namespace gearcore
