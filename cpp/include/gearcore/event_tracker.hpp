#pragma once
// Which flank touches during one CVODE integration: contact events from the root returns and the
// step-end resync, the impact memory, and the chatter guard. Shared by the steady record
// (simulation.cpp) and the speed ramp (runup.cpp).
#include <deque>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "gearcore/cvode_integrator.hpp"
#include "gearcore/errors.hpp"
#include "gearcore/gear_pair_model.hpp"
#include "gearcore/simulation.hpp"

namespace gearcore {

// "(rpm R, torque T N*m)" of a steady model, for error messages
inline std::string where(const GearPairModel& m) {
  return "(rpm " + format_number(m.shaft_frequency_hz() * 60.0) + ", torque " +
         format_number(m.static_mesh_force_N() * m.base_radius_pinion_m()) + " N*m)";
}

// Which flank touches, from CVODE's root returns and a check of the state at every other step
// end; contact events into the record, the impact memory, and the chatter guard.
class EventTracker {
 public:
  // `where(tau)` names the operating point in error messages, e.g. "(rpm R, torque T N*m)".
  EventTracker(const GearPairModel& model, const SimulationOptions& opt, CvodeIntegrator& integ, Flank initial,
               std::function<std::string(double)> where)
      : model_(model), opt_(opt), integ_(integ), tracked_(initial),
        tau_mesh_(model.natural_frequency_rad_s() / model.mesh_frequency_hz()), where_(std::move(where)) {}

  // Handle a root return at tau; returns true when the integration should restart there.
  bool on_roots(double tau, double rec_start, std::vector<ContactEvent>* out, SolverStats& stats) {
    int info[GearPairModel::kRootCount] = {0, 0, 0, 0};
    integ_.root_info(info, tau);
    stats.root_returns++;
    bool restart = false;
    // exits before entries so a drive exit and back entry at one instant keep order
    if (info[0] == -1 && tracked_ == Flank::drive) restart |= change(tau, Flank::none, Flank::drive, false, true);
    if (info[1] == 1 && tracked_ == Flank::back) restart |= change(tau, Flank::none, Flank::back, false, true);
    if (info[0] == 1 && tracked_ != Flank::drive) restart |= change(tau, Flank::drive, Flank::drive, true, true);
    if (info[1] == -1 && tracked_ != Flank::back) restart |= change(tau, Flank::back, Flank::back, true, true);
    if (integ_.roots() > 2) {
      if ((info[2] != 0 && tracked_ == Flank::drive) || (info[3] != 0 && tracked_ == Flank::back)) {
        stats.kink_roots++;
        restart = true;
      }
    }
    flush(rec_start, out, stats);
    return restart && opt_.restart_at_events;
  }

  Flank tracked() const { return tracked_; }
  // The operating point at tau, for error messages.
  std::string where(double tau) const { return where_(tau); }

  // Resynchronise the tracked flank with the state at a step end (a pair of crossings inside one
  // step is invisible to sign-change rootfinding; the right-hand side is state-based regardless).
  // Returns true when the flank changed: the integration restarts there, as at a root, so that
  // the kink roots are armed for the new flank.
  bool resync(double tau, double rec_start, std::vector<ContactEvent>* out, SolverStats& stats) {
    const Flank actual = model_.flank(integ_.excitation(tau), integ_.y());
    if (actual == tracked_) return false;
    stats.resynced_events++;
    if (tracked_ != Flank::none) change(tau, Flank::none, tracked_, false, false);
    if (actual != Flank::none) change(tau, actual, actual, true, false);
    flush(rec_start, out, stats);
    return opt_.restart_at_events;
  }

 private:
  // Records the event of `flank` (entry or exit) and tracks `next`; always true (a restart point).
  // `located`: at a root (the boundary itself), not a step end past it.
  bool change(double tau, Flank next, Flank flank, bool entry, bool located) {
    const double rate = model_.penetration_rate_m_per_s(integ_.excitation(tau), integ_.y(), flank);
    guard_chatter(tau);
    integ_.set_impact_velocity(tau, flank, entry ? std::fabs(rate) : 0.0, located);
    pending_.push_back({tau, flank, entry, rate});
    tracked_ = next;
    return true;
  }

  void flush(double rec_start, std::vector<ContactEvent>* out, SolverStats& stats) {
    const double wn = model_.natural_frequency_rad_s();
    stats.contact_events += static_cast<long>(pending_.size());
    if (out)
      for (auto e : pending_) out->push_back({(e.time_s - rec_start) / wn, e.flank, e.entry, e.penetration_rate_m_per_s});
    pending_.clear();
  }

  // flood guard: too many events within one mesh period is chatter the model cannot resolve
  void guard_chatter(double tau) {
    event_times_.push_back(tau);
    while (static_cast<int>(event_times_.size()) > opt_.max_events_per_mesh_period) event_times_.pop_front();
    if (static_cast<int>(event_times_.size()) == opt_.max_events_per_mesh_period && tau - event_times_.front() < tau_mesh_) {
      std::ostringstream os;
      os << "contact chatter: " << opt_.max_events_per_mesh_period << " contact events within one mesh period at t = "
         << format_number(tau / model_.natural_frequency_rad_s()) << " s " << where_(tau)
         << "; raise max_events_per_mesh_period or add damping";
      throw SolverError(os.str(), tau / model_.natural_frequency_rad_s());
    }
  }

  const GearPairModel& model_;
  const SimulationOptions& opt_;
  CvodeIntegrator& integ_;
  Flank tracked_;
  double tau_mesh_;
  std::deque<double> event_times_;
  std::vector<ContactEvent> pending_;  // time_s holds tau until flushed
  std::function<std::string(double)> where_;
};

}  // namespace gearcore
