#include "gearcore/small_nvector.hpp"

#include <nvector/nvector_serial.h>

#include <cmath>
#include <cstdlib>
#include <new>

#include "gearcore/sundials_compat.hpp"

namespace gearcore {

namespace {

using compat::sunbool;

// One allocation: the serial content header, then the data it points to.
template <int N>
struct Block {
  _N_VectorContent_Serial content;
  sunrealtype data[N];
};

inline sunrealtype* d(N_Vector v) { return static_cast<N_VectorContent_Serial>(v->content)->data; }

// Each operation below rounds like N_VLinearSum_Serial & co. and like the generic fall-backs of
// sundials_nvector.c for the fused and vector-array operations (the serial vector leaves those
// NULL by default): products by +-1 are exact, so only SUNDIALS' a (x + y) and a (x - y) special
// cases need their own branch.
template <int N>
struct Ops {
  static void linear_sum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z) {
    const sunrealtype *xd = d(x), *yd = d(y);
    sunrealtype* zd = d(z);
    if (a == 1.0 && (b == 1.0 || b == -1.0)) {  // CVODE's predictor and its undo: most calls; exact
      if (b == 1.0) {
        for (int i = 0; i < N; ++i) zd[i] = xd[i] + yd[i];
      } else {
        for (int i = 0; i < N; ++i) zd[i] = xd[i] - yd[i];
      }
    } else if (a == b && a != 1.0 && a != -1.0) {
      for (int i = 0; i < N; ++i) zd[i] = a * (xd[i] + yd[i]);
    } else if (a == -b && a != 1.0 && a != -1.0) {
      for (int i = 0; i < N; ++i) zd[i] = a * (xd[i] - yd[i]);
    } else {
      for (int i = 0; i < N; ++i) zd[i] = a * xd[i] + b * yd[i];
    }
  }
  static void constant(sunrealtype c, N_Vector z) {
    sunrealtype* zd = d(z);
    for (int i = 0; i < N; ++i) zd[i] = c;
  }
  static void prod(N_Vector x, N_Vector y, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = d(x)[i] * d(y)[i];
  }
  static void div(N_Vector x, N_Vector y, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = d(x)[i] / d(y)[i];
  }
  static void scale(sunrealtype c, N_Vector x, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = c * d(x)[i];
  }
  static void abs(N_Vector x, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = std::fabs(d(x)[i]);
  }
  static void inv(N_Vector x, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = 1.0 / d(x)[i];
  }
  static void add_const(N_Vector x, sunrealtype b, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = d(x)[i] + b;
  }
  static sunrealtype dot(N_Vector x, N_Vector y) {
    sunrealtype s = 0.0;
    for (int i = 0; i < N; ++i) s += d(x)[i] * d(y)[i];
    return s;
  }
  static sunrealtype max_norm(N_Vector x) {
    sunrealtype m = 0.0;
    for (int i = 0; i < N; ++i) m = std::fabs(d(x)[i]) > m ? std::fabs(d(x)[i]) : m;
    return m;
  }
  static sunrealtype wsqr_sum(N_Vector x, N_Vector w) {
    sunrealtype s = 0.0;
    for (int i = 0; i < N; ++i) {
      const sunrealtype p = d(x)[i] * d(w)[i];
      s += p * p;
    }
    return s;
  }
  static sunrealtype wsqr_sum_mask(N_Vector x, N_Vector w, N_Vector id) {
    sunrealtype s = 0.0;
    for (int i = 0; i < N; ++i) {
      if (d(id)[i] > 0.0) {
        const sunrealtype p = d(x)[i] * d(w)[i];
        s += p * p;
      }
    }
    return s;
  }
  static sunrealtype rsqrt(sunrealtype v) { return v <= 0.0 ? 0.0 : std::sqrt(v); }
  static sunrealtype wrms_norm(N_Vector x, N_Vector w) { return rsqrt(wsqr_sum(x, w) / N); }
  static sunrealtype wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) { return rsqrt(wsqr_sum_mask(x, w, id) / N); }
  static sunrealtype wl2_norm(N_Vector x, N_Vector w) { return rsqrt(wsqr_sum(x, w)); }
  static sunrealtype min(N_Vector x) {
    sunrealtype m = d(x)[0];
    for (int i = 1; i < N; ++i) m = d(x)[i] < m ? d(x)[i] : m;
    return m;
  }
  static sunrealtype l1_norm(N_Vector x) {
    sunrealtype s = 0.0;
    for (int i = 0; i < N; ++i) s += std::fabs(d(x)[i]);
    return s;
  }
  static void compare(sunrealtype c, N_Vector x, N_Vector z) {
    for (int i = 0; i < N; ++i) d(z)[i] = std::fabs(d(x)[i]) >= c ? 1.0 : 0.0;
  }
  static sunbool inv_test(N_Vector x, N_Vector z) {
    sunbool ok = SUNTRUE;
    for (int i = 0; i < N; ++i) {
      if (d(x)[i] == 0.0) ok = SUNFALSE;
      else d(z)[i] = 1.0 / d(x)[i];
    }
    return ok;
  }

  // z = sum c_j X_j, as N_VScale then N_VLinearSum(c_j, X_j, 1, z, z): a later X_j that is z
  // itself reads the partial sum.
  static int linear_combination(int nvec, sunrealtype* c, N_Vector* X, N_Vector z) {
    sunrealtype* zd = d(z);
    for (int i = 0; i < N; ++i) {
      sunrealtype acc = c[0] * d(X[0])[i];
      for (int j = 1; j < nvec; ++j) acc += c[j] * (X[j] == z ? acc : d(X[j])[i]);
      zd[i] = acc;
    }
    return 0;
  }
  // Z_j = a_j x + Y_j
  static int scale_add_multi(int nvec, sunrealtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
    for (int j = 0; j < nvec; ++j)
      for (int i = 0; i < N; ++i) d(Z[j])[i] = a[j] * d(x)[i] + d(Y[j])[i];
    return 0;
  }
  static int dot_prod_multi(int nvec, N_Vector x, N_Vector* Y, sunrealtype* out) {
    for (int j = 0; j < nvec; ++j) out[j] = dot(x, Y[j]);
    return 0;
  }
  static int linear_sum_array(int nvec, sunrealtype a, N_Vector* X, sunrealtype b, N_Vector* Y, N_Vector* Z) {
    for (int j = 0; j < nvec; ++j) linear_sum(a, X[j], b, Y[j], Z[j]);
    return 0;
  }
  static int scale_array(int nvec, sunrealtype* c, N_Vector* X, N_Vector* Z) {
    for (int j = 0; j < nvec; ++j) scale(c[j], X[j], Z[j]);
    return 0;
  }
  static int const_array(int nvec, sunrealtype c, N_Vector* Z) {
    for (int j = 0; j < nvec; ++j) constant(c, Z[j]);
    return 0;
  }
  static int wrms_norm_array(int nvec, N_Vector* X, N_Vector* W, sunrealtype* out) {
    for (int j = 0; j < nvec; ++j) out[j] = wrms_norm(X[j], W[j]);
    return 0;
  }
  static int wrms_norm_mask_array(int nvec, N_Vector* X, N_Vector* W, N_Vector id, sunrealtype* out) {
    for (int j = 0; j < nvec; ++j) out[j] = wrms_norm_mask(X[j], W[j], id);
    return 0;
  }
  // Z[j][i] = a_j X_i + Y[j][i]
  static int scale_add_multi_array(int nvec, int nsum, sunrealtype* a, N_Vector* X, N_Vector** Y, N_Vector** Z) {
    for (int i = 0; i < nvec; ++i)
      for (int j = 0; j < nsum; ++j)
        for (int k = 0; k < N; ++k) d(Z[j][i])[k] = a[j] * d(X[i])[k] + d(Y[j][i])[k];
    return 0;
  }
  static int linear_combination_array(int nvec, int nsum, sunrealtype* c, N_Vector** X, N_Vector* Z) {
    constexpr int kMaxSum = 64;
    if (nsum > kMaxSum) return -1;
    N_Vector column[kMaxSum];
    for (int i = 0; i < nvec; ++i) {
      for (int j = 0; j < nsum; ++j) column[j] = X[j][i];
      linear_combination(nsum, c, column, Z[i]);
    }
    return 0;
  }

  static N_Vector clone_empty(N_Vector w);
  static N_Vector clone(N_Vector w);
  static void destroy(N_Vector v) {
    if (!v) return;
    std::free(v->content);
    v->content = nullptr;
    N_VFreeEmpty(v);
  }
  static void install(N_Vector v);
};

template <int N>
N_Vector new_with_content(SUNContext ctx, bool with_data) {
  N_Vector v = N_VNewEmpty(ctx);
  if (!v) return nullptr;
  void* raw = std::malloc(sizeof(Block<N>));
  if (!raw) {
    N_VFreeEmpty(v);
    return nullptr;
  }
  auto* block = new (raw) Block<N>;
  block->content.length = N;
  block->content.own_data = SUNFALSE;  // the data lives in the content's allocation
  block->content.data = with_data ? block->data : nullptr;
  v->content = &block->content;
  Ops<N>::install(v);
  return v;
}

template <int N>
N_Vector Ops<N>::clone_empty(N_Vector w) {
  return w ? new_with_content<N>(w->sunctx, false) : nullptr;
}

template <int N>
N_Vector Ops<N>::clone(N_Vector w) {
  return w ? new_with_content<N>(w->sunctx, true) : nullptr;
}

template <int N>
void Ops<N>::install(N_Vector v) {
  N_Vector_Ops o = v->ops;
  // layout queries: the serial ones read the same content
  o->nvgetvectorid = N_VGetVectorID_Serial;
  o->nvspace = N_VSpace_Serial;
  o->nvgetarraypointer = N_VGetArrayPointer_Serial;
  o->nvsetarraypointer = N_VSetArrayPointer_Serial;
  o->nvgetlength = N_VGetLength_Serial;
  o->nvgetlocallength = N_VGetLength_Serial;
  o->nvbufsize = N_VBufSize_Serial;
  o->nvbufpack = N_VBufPack_Serial;
  o->nvbufunpack = N_VBufUnpack_Serial;
  o->nvprint = N_VPrint_Serial;
  o->nvprintfile = N_VPrintFile_Serial;
  o->nvconstrmask = o->nvconstrmasklocal = N_VConstrMask_Serial;  // rare in CVODE: not worth a copy
  o->nvminquotient = o->nvminquotientlocal = N_VMinQuotient_Serial;
  // allocation
  o->nvclone = clone;
  o->nvcloneempty = clone_empty;
  o->nvdestroy = destroy;
  // standard operations
  o->nvlinearsum = linear_sum;
  o->nvconst = constant;
  o->nvprod = prod;
  o->nvdiv = div;
  o->nvscale = scale;
  o->nvabs = abs;
  o->nvinv = inv;
  o->nvaddconst = add_const;
  o->nvdotprod = o->nvdotprodlocal = dot;
  o->nvmaxnorm = o->nvmaxnormlocal = max_norm;
  o->nvwrmsnorm = wrms_norm;
  o->nvwrmsnormmask = wrms_norm_mask;
  o->nvmin = o->nvminlocal = min;
  o->nvwl2norm = wl2_norm;
  o->nvl1norm = o->nvl1normlocal = l1_norm;
  o->nvcompare = compare;
  o->nvinvtest = o->nvinvtestlocal = inv_test;
  o->nvwsqrsumlocal = wsqr_sum;
  o->nvwsqrsummasklocal = wsqr_sum_mask;
  // fused and vector-array operations
  o->nvlinearcombination = linear_combination;
  o->nvscaleaddmulti = scale_add_multi;
  o->nvdotprodmulti = dot_prod_multi;
  o->nvlinearsumvectorarray = linear_sum_array;
  o->nvscalevectorarray = scale_array;
  o->nvconstvectorarray = const_array;
  o->nvwrmsnormvectorarray = wrms_norm_array;
  o->nvwrmsnormmaskvectorarray = wrms_norm_mask_array;
  o->nvscaleaddmultivectorarray = scale_add_multi_array;
  o->nvlinearcombinationvectorarray = linear_combination_array;
}

}  // namespace

// 2 and 4: the states; 6 and 20 (8 and 24): a state with its n x n sensitivity matrix (and a
// parameter's column)
bool small_vector_supported(int length) {
  return length == 2 || length == 4 || length == 6 || length == 8 || length == 20 || length == 24;
}

N_Vector make_small_vector(int length, SUNContext ctx) {
  switch (length) {
    case 2: return new_with_content<2>(ctx, true);
    case 4: return new_with_content<4>(ctx, true);
    case 6: return new_with_content<6>(ctx, true);
    case 8: return new_with_content<8>(ctx, true);
    case 20: return new_with_content<20>(ctx, true);
    case 24: return new_with_content<24>(ctx, true);
    default: return N_VNew_Serial(length, ctx);
  }
}

}  // namespace gearcore
