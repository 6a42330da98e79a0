#pragma once
// Every difference between SUNDIALS 6.4 and 7.x that gearcore meets lives here.
#include <cvode/cvode.h>
#include <sundials/sundials_config.h>
#include <sundials/sundials_context.hpp>
#include <sundials/sundials_types.h>

#include <cstdlib>
#include <string>

namespace gearcore::compat {

#if SUNDIALS_VERSION_MAJOR >= 7
using sunbool = sunbooleantype;
#else
using sunbool = booleantype;
#endif

// Name of a CVODE return flag, e.g. "CV_TOO_MUCH_WORK". CVODE mallocs the string in both versions.
inline std::string cvode_flag_name(long flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name ? name : "UNKNOWN";
  std::free(name);
  return out;
}

// Collects SUNDIALS error messages instead of letting them print to stderr.
struct ErrorSink {
  std::string last_message;
};

#if SUNDIALS_VERSION_MAJOR >= 7
inline void sink_handler(int line, const char* func, const char* file, const char* msg, SUNErrCode code,
                         void* data, SUNContext) {
  (void)line; (void)file; (void)code;
  auto* sink = static_cast<ErrorSink*>(data);
  sink->last_message = std::string(func ? func : "") + ": " + (msg ? msg : "");
}
// In 7.x handlers belong to the context.
inline int install_error_sink(SUNContext ctx, void* /*cvode_mem*/, ErrorSink* sink) {
  SUNContext_ClearErrHandlers(ctx);
  return SUNContext_PushErrHandler(ctx, sink_handler, sink);
}
#else
inline void sink_handler(int error_code, const char* module, const char* function, char* msg, void* data) {
  (void)error_code;
  auto* sink = static_cast<ErrorSink*>(data);
  sink->last_message = std::string(module ? module : "") + "." + (function ? function : "") + ": " + (msg ? msg : "");
}
// In 6.x handlers belong to the integrator memory.
inline int install_error_sink(SUNContext /*ctx*/, void* cvode_mem, ErrorSink* sink) {
  return CVodeSetErrHandlerFn(cvode_mem, sink_handler, sink);
}
#endif

}  // namespace gearcore::compat
