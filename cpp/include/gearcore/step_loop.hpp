#pragma once
// One CVODE integration advanced to a stop time step by step, with its guards: a target within
// rounding of the current time counts as reached, a run of returns without progress and a run past
// the step budget are errors naming the operating point, and every root return or step end goes
// through the event tracker (a restart where it says so). Shared by the steady record
// (simulation.cpp) and the speed ramp (runup.cpp).
#include <cvode/cvode.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gearcore/cvode_integrator.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/event_tracker.hpp"
#include "gearcore/simulation.hpp"

namespace gearcore {

class StepLoop {
 public:
  // `opt` gives the step budget (max_steps) and the method named in its error; `stats` holds the
  // counters of the integrator's earlier restarts (its steps count against the budget).
  StepLoop(CvodeIntegrator& integ, EventTracker& events, const SimulationOptions& opt, SolverStats& stats)
      : integ_(integ), events_(events), opt_(opt), stats_(stats), wn_(integ.natural_frequency_rad_s()) {}

  // From tau to tau_end (tau is left at tau_end). After every step, on_step(ta, tb) with the step's
  // span [ta, tb] (samples and ranges are read from the dense output there); the events of the
  // record go into `out` (nullptr: none), their times from rec_start.
  template <class OnStep>
  void run(double& tau, double tau_end, double rec_start, std::vector<ContactEvent>* out, OnStep&& on_step) {
    // a target within rounding of the current time (a marker computed two ways) is reached
    if (tau_end - tau <= 1e-12 * std::max(1.0, std::fabs(tau))) {
      tau = std::max(tau, tau_end);
      return;
    }
    integ_.set_stop_time(tau_end);
    long stalled = 0;
    while (tau < tau_end) {
      double tret = tau;
      const int flag = integ_.step(tau_end, &tret);
      if (flag < 0) integ_.check(flag, ("CVode " + events_.where(tret)).c_str(), tret);
      on_step(tau, tret);
      stalled = (tret - tau <= 1e-13 * std::max(1.0, std::fabs(tret))) ? stalled + 1 : 0;
      if (stalled > 1000)
        throw SolverError("CVode made no progress over 1000 returns at t = " + format_number(tret / wn_) + " s " +
                              events_.where(tret), tret / wn_);
      tau = tret;
      const bool restart = flag == CV_ROOT_RETURN ? events_.on_roots(tret, rec_start, out, stats_)
                                                  : events_.resync(tret, rec_start, out, stats_);
      if (restart) {  // at a stop time too: the next stretch starts with the kink roots of the new flank
        integ_.restart(tret, events_.tracked(), stats_);
        if (flag != CV_TSTOP_RETURN) integ_.set_stop_time(tau_end);
      }
      check_step_budget(tret);
      if (flag == CV_TSTOP_RETURN) break;
    }
    tau = tau_end;
  }

 private:
  void check_step_budget(double tau) const {
    if (stats_.steps + integ_.steps_so_far() <= opt_.max_steps) return;
    throw SolverError("more than max_steps = " + std::to_string(opt_.max_steps) + " internal steps at t = " +
                          format_number(tau / wn_) + " s " + events_.where(tau) +
                          (opt_.method != IntegratorMethod::bdf ? "; a stiff case may want method=\"bdf\"" : ""),
                      tau / wn_);
  }

  CvodeIntegrator& integ_;
  EventTracker& events_;
  const SimulationOptions& opt_;
  SolverStats& stats_;
  double wn_;
};

}  // namespace gearcore
