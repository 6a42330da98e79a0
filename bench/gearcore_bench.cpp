// gearcore_bench: speed and accuracy of the gearcore core at benchmark operating points, the
// solver-choice comparison behind the README's defaults, and a speed sweep on 1 and p threads.
//
//   gearcore_bench [--points 300:5000:1.5,...] [--rtol R --atol A | --tune] [--target 1e-6]
//                  [--method adams|bdf] [--nonlinear fixed_point|newton] [--kink-roots on|off]
//                  [--vector small|serial] [--transient-tolerance-factor F] [--velocity-atol-factor F] [--profile]
//                  [--compare] [--sweep N] [--sweep-threads 1,2] [--sweep-rtol R]
//                  [--repeat N] [--min-time S] [--csv FILE] [--md FILE] [--quiet]
//
// DF error: relative to a converged reference, gearcore itself at rtol 1e-12, atol 1e-14
// (--ref-rtol, --ref-atol). --tune picks, per point, the fastest rtol of a ladder (atol = rtol/100)
// whose DF error is <= --target both there and at the next tighter rung (so the pick is not a
// lucky cancellation). The markdown tables go to stdout (and --md), one CSV row per measurement
// to --csv.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <sys/resource.h>

#include "gearcore/model_config.hpp"
#include "gearcore/operating_point.hpp"
#include "gearcore/simulation.hpp"
#include "gearcore/sweep.hpp"

using namespace gearcore;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// CPU time of the whole process (all threads), s.
double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto seconds = [](const timeval& tv) { return static_cast<double>(tv.tv_sec) + 1e-6 * static_cast<double>(tv.tv_usec); };
  return seconds(u.ru_utime) + seconds(u.ru_stime);
}

struct Point {
  double rpm, torque, exponent;
  std::string label() const {
    std::ostringstream os;
    os << rpm << " rpm / " << torque << " N m / n " << exponent;
    return os.str();
  }
};

struct Solver {
  IntegratorMethod method = IntegratorMethod::adams;
  NonlinearSolverKind nonlinear = NonlinearSolverKind::fixed_point;
  bool kink_roots = true;
  bool small_vector = true;  // --vector small|serial
  double transient_tolerance_factor = SimulationOptions{}.transient_tolerance_factor;  // --transient-tolerance-factor
  double velocity_atol_factor = SimulationOptions{}.velocity_atol_factor;  // --velocity-atol-factor
  std::string name() const {
    std::string s = method == IntegratorMethod::adams ? "adams" : "bdf";
    s += nonlinear == NonlinearSolverKind::newton ? "/newton" : "/fixed_point";
    s += kink_roots ? ", kinks on" : ", kinks off";
    if (!small_vector) s += ", serial N_Vector";
    if (transient_tolerance_factor != SimulationOptions{}.transient_tolerance_factor) {
      std::ostringstream os;
      os << ", transient at " << transient_tolerance_factor << "x tol";
      s += os.str();
    }
    if (velocity_atol_factor != SimulationOptions{}.velocity_atol_factor) {
      std::ostringstream os;
      os << ", velocity atol x" << velocity_atol_factor;
      s += os.str();
    }
    return s;
  }
};

struct Args {
  std::vector<Point> points{{300, 5000, 1.5}, {1000, 5000, 1.5}, {2500, 5000, 1.5}, {800, 500, 1.0}};
  double rtol = 1e-8, atol = 1e-10;
  bool atol_given = false;
  bool tune = false;
  double target = 1e-6;
  double ref_rtol = 1e-12, ref_atol = 1e-14;
  Solver solver;
  bool compare = false;
  bool run_points = true;
  int sweep = 300;
  double sweep_lo = 50, sweep_hi = 3000, sweep_torque = 5000, sweep_exponent = 1.5;
  double sweep_rtol = 0;  // 0: the tightest rtol picked for the points (or --rtol)
  std::vector<int> sweep_threads;
  int repeat = 3;
  double min_time = 0.3;
  std::string csv, md;
  bool quiet = false;
  bool profile = false;  // one simulation per point at --rtol, no reference: for callgrind
  bool grid = false;     // the 32-point accuracy grid of issue 13
  std::vector<double> grid_rtols{1e-7, 3e-8, 1e-8, 3e-9, 1e-9};
};

[[noreturn]] void usage(const std::string& msg) {
  std::cerr << "gearcore_bench: " << msg << "\n"
            << "usage: gearcore_bench [--points RPM:TORQUE:N,...] [--rtol R] [--atol A] [--tune] [--target E]\n"
            << "       [--method adams|bdf] [--nonlinear fixed_point|newton] [--kink-roots on|off] [--compare]\n"
            << "       [--vector small|serial] [--transient-tolerance-factor F] [--velocity-atol-factor F] [--profile (one run per point at --rtol, no reference)]\n"
            << "       [--grid [--grid-rtols 1e-7,1e-8,...] (32-point DF accuracy grid against --ref-rtol)]\n"
            << "       [--no-points] [--sweep N] [--sweep-range LO:HI] [--sweep-threads 1,2] [--sweep-rtol R]\n"
            << "       [--ref-rtol R] [--ref-atol A] [--repeat N] [--min-time S] [--csv FILE] [--md FILE] [--quiet]\n";
  std::exit(2);
}

double to_double(const std::string& s, const std::string& flag) {
  try {
    std::size_t pos = 0;
    const double v = std::stod(s, &pos);
    if (pos != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    usage(flag + ": expected a number, got '" + s + "'");
  }
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(s);
  while (std::getline(is, cur, sep))
    if (!cur.empty()) out.push_back(cur);
  return out;
}

// The command line, one flag at a time; value() takes the flag's argument.
struct ArgReader {
  int argc;
  char** argv;
  int i = 1;
  std::string value() {
    if (i + 1 >= argc) usage(std::string(argv[i]) + " needs a value");
    return argv[++i];
  }
};

// A two-valued flag: true for `yes`, false for `no`, usage error otherwise.
bool either(const std::string& flag, const std::string& v, const char* yes, const char* no) {
  if (v == yes) return true;
  if (v != no) usage(flag + ": expected " + yes + " or " + no);
  return false;
}

bool parse_solver_flag(const std::string& f, ArgReader& r, Solver& s) {
  if (f == "--method") {
    s.method = either(f, r.value(), "adams", "bdf") ? IntegratorMethod::adams : IntegratorMethod::bdf;
  } else if (f == "--nonlinear") {
    s.nonlinear = either(f, r.value(), "fixed_point", "newton") ? NonlinearSolverKind::fixed_point
                                                                 : NonlinearSolverKind::newton;
  } else if (f == "--kink-roots") {
    s.kink_roots = either(f, r.value(), "on", "off");
  } else if (f == "--vector") {
    s.small_vector = either(f, r.value(), "small", "serial");
  } else if (f == "--transient-tolerance-factor") {
    s.transient_tolerance_factor = to_double(r.value(), f);
  } else if (f == "--velocity-atol-factor") {
    s.velocity_atol_factor = to_double(r.value(), f);
  } else {
    return false;
  }
  return true;
}

bool parse_sweep_flag(const std::string& f, ArgReader& r, Args& a) {
  if (f == "--sweep") {
    a.sweep = static_cast<int>(to_double(r.value(), f));
  } else if (f == "--sweep-range") {
    const auto parts = split(r.value(), ':');
    if (parts.size() != 2) usage("--sweep-range: expected LO:HI");
    a.sweep_lo = to_double(parts[0], f);
    a.sweep_hi = to_double(parts[1], f);
  } else if (f == "--sweep-torque") {
    a.sweep_torque = to_double(r.value(), f);
  } else if (f == "--sweep-rtol") {
    a.sweep_rtol = to_double(r.value(), f);
  } else if (f == "--sweep-threads") {
    for (const auto& t : split(r.value(), ',')) a.sweep_threads.push_back(static_cast<int>(to_double(t, f)));
  } else {
    return false;
  }
  return true;
}

// Timing, output and the modes other than the benchmark points.
bool parse_run_flag(const std::string& f, ArgReader& r, Args& a) {
  if (f == "--repeat") {
    a.repeat = std::max(1, static_cast<int>(to_double(r.value(), f)));
  } else if (f == "--min-time") {
    a.min_time = to_double(r.value(), f);
  } else if (f == "--csv") {
    a.csv = r.value();
  } else if (f == "--md") {
    a.md = r.value();
  } else if (f == "--grid") {
    a.grid = true;
  } else if (f == "--grid-rtols") {
    a.grid_rtols.clear();
    for (const auto& t : split(r.value(), ',')) a.grid_rtols.push_back(to_double(t, f));
  } else if (f == "--profile") {
    a.profile = true;
  } else if (f == "--quiet") {
    a.quiet = true;
  } else {
    return false;
  }
  return true;
}

std::vector<Point> parse_points(const std::string& f, const std::string& list) {
  std::vector<Point> points;
  for (const auto& p : split(list, ',')) {
    const auto parts = split(p, ':');
    if (parts.size() < 2 || parts.size() > 3) usage("--points: expected RPM:TORQUE[:EXPONENT], got '" + p + "'");
    points.push_back({to_double(parts[0], f), to_double(parts[1], f), parts.size() == 3 ? to_double(parts[2], f) : 1.5});
  }
  return points;
}

bool parse_point_flag(const std::string& f, ArgReader& r, Args& a) {
  if (f == "--points") {
    a.points = parse_points(f, r.value());
  } else if (f == "--rtol") {
    a.rtol = to_double(r.value(), f);
  } else if (f == "--atol") {
    a.atol = to_double(r.value(), f);
    a.atol_given = true;
  } else if (f == "--tune") {
    a.tune = true;
  } else if (f == "--target") {
    a.target = to_double(r.value(), f);
  } else if (f == "--ref-rtol") {
    a.ref_rtol = to_double(r.value(), f);
  } else if (f == "--ref-atol") {
    a.ref_atol = to_double(r.value(), f);
  } else if (f == "--compare") {
    a.compare = true;
  } else if (f == "--no-points") {
    a.run_points = false;
  } else {
    return false;
  }
  return true;
}

Args parse(int argc, char** argv) {
  Args a;
  for (ArgReader r{argc, argv}; r.i < argc; ++r.i) {
    const std::string f = argv[r.i];
    if (parse_point_flag(f, r, a) || parse_solver_flag(f, r, a.solver) || parse_sweep_flag(f, r, a) ||
        parse_run_flag(f, r, a))
      continue;
    if (f == "-h" || f == "--help") usage("help");
    usage("unknown flag " + f);
  }
  if (!a.atol_given) a.atol = a.rtol * 1e-2;
  if (a.sweep_threads.empty()) {
    const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    a.sweep_threads = {1};
    if (hw > 1) a.sweep_threads.push_back(hw);
  }
  return a;
}

ModelConfig config_for(const Point& p) {
  ModelConfig c;  // the chen2014 preset
  c.mesh.exponent = p.exponent;
  validate(c);
  return c;
}

SimulationOptions options_for(const Solver& s, double rtol, double atol) {
  SimulationOptions o;
  o.rtol = rtol;
  o.atol = atol;
  o.method = s.method;
  o.nonlinear = s.nonlinear;
  o.kink_roots = s.kink_roots;
  o.small_vector = s.small_vector;
  o.transient_tolerance_factor = s.transient_tolerance_factor;
  o.velocity_atol_factor = s.velocity_atol_factor;
  return o;
}

double mesh_periods(const SimulationResult& r) {
  const double simulated = r.transient_s + (r.revolutions + r.extra_revolutions) / r.shaft_frequency_hz;
  return simulated * r.mesh_frequency_hz;
}

struct Measurement {
  std::string section, point, solver;
  double rtol = 0, atol = 0;
  double time_s = NAN;  // median wall time of one simulation
  int runs = 0;
  SimulationResult result;
  double df_ref = NAN, rel_err = NAN;
  bool ok = false;
  std::string error;
};

// Median wall time over at least `repeat` runs and `min_time` seconds (at most 50 runs).
Measurement measure(const Point& p, const Solver& s, double rtol, double atol, double df_ref, int repeat,
                    double min_time) {
  Measurement m;
  m.point = p.label();
  m.solver = s.name();
  m.rtol = rtol;
  m.atol = atol;
  m.df_ref = df_ref;
  const ModelConfig c = config_for(p);
  const SimulationOptions o = options_for(s, rtol, atol);
  std::vector<double> times;
  const auto start = Clock::now();
  try {
    while (static_cast<int>(times.size()) < repeat || (seconds_since(start) < min_time && times.size() < 50)) {
      const auto t0 = Clock::now();
      m.result = simulate(c, {p.rpm, p.torque}, o);
      times.push_back(seconds_since(t0));
    }
    m.ok = true;
  } catch (const std::exception& e) {
    m.error = e.what();
    return m;
  }
  std::sort(times.begin(), times.end());
  const std::size_t n = times.size();
  m.time_s = n % 2 ? times[n / 2] : 0.5 * (times[n / 2 - 1] + times[n / 2]);
  m.runs = static_cast<int>(n);
  m.rel_err = std::fabs(m.result.df / df_ref - 1.0);
  return m;
}

const std::vector<double> kLadder = {1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11};

// The fastest ladder rung meeting the target there and at the next tighter rung (so that a lucky
// cancellation does not count). The ladder is walked with single runs, from loose to tight, up to
// `rungs` rungs; the three fastest qualifying rungs are then re-timed and the fastest is kept.
Measurement tune(const Point& p, const Solver& s, double df_ref, double target, int repeat, double min_time,
                 std::size_t rungs = kLadder.size(), std::vector<Measurement>* ladder = nullptr) {
  std::vector<Measurement> local;
  std::vector<Measurement>& runs = ladder ? *ladder : local;
  runs.clear();
  for (std::size_t i = 0; i < std::min(rungs, kLadder.size()); ++i)
    runs.push_back(measure(p, s, kLadder[i], kLadder[i] * 1e-2, df_ref, 1, 0.0));
  std::vector<int> ok;
  for (std::size_t i = 0; i + 1 < runs.size(); ++i)
    if (runs[i].ok && runs[i].rel_err <= target && runs[i + 1].ok && runs[i + 1].rel_err <= target)
      ok.push_back(static_cast<int>(i));
  if (ok.empty()) {
    Measurement m = runs.back();
    m.ok = false;
    m.error = "no rtol of the ladder meets the target";
    return m;
  }
  std::sort(ok.begin(), ok.end(), [&](int a, int b) { return runs[a].time_s < runs[b].time_s; });
  Measurement pick;
  for (std::size_t k = 0; k < std::min<std::size_t>(3, ok.size()); ++k) {
    Measurement m = measure(p, s, kLadder[ok[k]], kLadder[ok[k]] * 1e-2, df_ref, repeat, min_time);
    if (m.ok && (!pick.ok || m.time_s < pick.time_s)) pick = m;
  }
  return pick;
}

std::string fmt(double v, const char* f = "%.3g") {
  if (std::isnan(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

struct Output {
  std::ostringstream md;
  std::vector<std::string> csv;
  bool quiet = false;
  void line(const std::string& s) {
    md << s << "\n";
    if (!quiet) std::cout << s << "\n" << std::flush;
  }
  void row(const Measurement& m, const std::string& extra_key = "", double extra = NAN) {
    const auto& r = m.result;
    const auto& st = r.stats;
    std::ostringstream os;
    os.precision(10);
    os << m.section << ",\"" << m.point << "\",\"" << m.solver << "\"," << m.rtol << "," << m.atol << ","
       << (m.ok ? 1 : 0) << "," << m.time_s << "," << (m.ok ? 1.0 / m.time_s : NAN) << "," << st.steps << ","
       << st.rhs_evals << "," << st.jac_evals << "," << st.error_test_failures << "," << st.root_returns << ","
       << st.kink_roots << "," << st.contact_events << "," << st.restarts << "," << mesh_periods(r) << ","
       << (m.ok ? m.time_s / mesh_periods(r) * 1e6 : NAN) << "," << r.df << "," << m.df_ref << "," << m.rel_err << ","
       << m.runs << "," << extra_key << "," << extra << ",";
    csv.push_back(os.str());
  }
};

const char* kCsvHeader =
    "section,point,solver,rtol,atol,ok,time_s,points_per_s,steps,rhs_evals,jac_evals,error_test_failures,"
    "root_returns,kink_roots,contact_events,restarts,mesh_periods,us_per_mesh_period,df,df_ref,df_rel_err,runs,"
    "extra_key,extra,cpu_utilisation";

// --profile: one line per point, the median wall time of --repeat runs (1 under callgrind).
void profile_points(const Args& args) {
  for (const auto& p : args.points) {
    std::vector<double> times;
    SimulationResult r;
    for (int k = 0; k < args.repeat; ++k) {
      const auto t0 = Clock::now();
      r = simulate(config_for(p), {p.rpm, p.torque}, options_for(args.solver, args.rtol, args.atol));
      times.push_back(seconds_since(t0));
    }
    std::sort(times.begin(), times.end());
    std::printf("%s: DF %.17g steps %ld rhs %ld roots %ld restarts %ld transient %.4f s record %.4f s extra revs %d "
                "time %.3f ms\n",
                p.label().c_str(), r.df, r.stats.steps, r.stats.rhs_evals, r.stats.root_returns, r.stats.restarts,
                r.transient_s, r.revolutions / r.shaft_frequency_hz, r.extra_revolutions, times[times.size() / 2] * 1e3);
  }
}

// DF error over the grid of issue 13: n 1 and 1.5, 500 and 5000 N m, 8 speeds 200..2900 rpm,
// each rtol (atol = rtol/100) against the reference at --ref-rtol/--ref-atol.
void accuracy_grid(const Args& args, Output& out) {
  std::vector<SweepTask> tasks;
  for (double n : {1.0, 1.5})
    for (double torque : {500.0, 5000.0})
      for (int k = 0; k < 8; ++k) tasks.push_back({config_for({0, 0, n}), {200.0 + 2700.0 * k / 7.0, torque}});
  auto run = [&](double rtol, double atol, bool reference) {
    SimulationOptions o = options_for(args.solver, rtol, atol);
    if (reference) {  // the reference at its tolerance throughout, the default weights
      o.transient_tolerance_factor = 1.0;
      o.velocity_atol_factor = SimulationOptions{}.velocity_atol_factor;
    }
    return run_tasks(tasks, o, 0);
  };
  const auto ref = run(args.ref_rtol, args.ref_atol, true);
  std::vector<std::vector<SweepOutcome>> at;
  for (double r : args.grid_rtols) at.push_back(run(r, r * 1e-2, false));
  std::string head = "| n | torque (N m) | rpm | DF ref |", rule = "|---|---|---|---|";
  for (double r : args.grid_rtols) { head += " err at " + fmt(r, "%.0e") + " |"; rule += "---|"; }
  out.line("### DF accuracy over the 32-point grid (reference rtol " + fmt(args.ref_rtol) + ", atol " + fmt(args.ref_atol) +
           "; atol = rtol/100)");
  out.line("");
  out.line(head);
  out.line(rule);
  std::vector<double> worst(args.grid_rtols.size(), 0.0);
  std::vector<int> over_1e6(args.grid_rtols.size(), 0), over_3e7(args.grid_rtols.size(), 0);
  std::vector<long> steps(args.grid_rtols.size(), 0);
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    std::string row = "| " + fmt(tasks[i].config.mesh.exponent, "%g") + " | " + fmt(tasks[i].op.torque_Nm, "%g") + " | " +
                      fmt(tasks[i].op.rpm, "%.0f") + " | " + (ref[i].ok ? fmt(ref[i].result.df, "%.9f") : "failed") + " |";
    for (std::size_t j = 0; j < at.size(); ++j) {
      const auto& o = at[j][i];
      if (!o.ok || !ref[i].ok) { row += " failed |"; continue; }
      const double e = std::fabs(o.result.df / ref[i].result.df - 1.0);
      worst[j] = std::max(worst[j], e);
      over_1e6[j] += e > 1e-6;
      over_3e7[j] += e > 3e-7;
      steps[j] += o.result.stats.steps;
      row += " " + fmt(e, "%.1e") + " |";
    }
    out.line(row);
  }
  std::string w = "| worst | | | |", c6 = "| points > 1e-6 | | | |", c3 = "| points > 3e-7 | | | |", st = "| steps, all 32 | | | |";
  for (std::size_t j = 0; j < at.size(); ++j) {
    w += " " + fmt(worst[j], "%.1e") + " |";
    c6 += " " + std::to_string(over_1e6[j]) + " |";
    c3 += " " + std::to_string(over_3e7[j]) + " |";
    st += " " + std::to_string(steps[j]) + " |";
  }
  out.line(w);
  out.line(c3);
  out.line(c6);
  out.line(st);
  out.line("");
}

// A table's title, a blank line, its header and its rule.
void table_head(Output& out, const std::string& title, const std::string& head, const std::string& rule) {
  out.line(title);
  out.line("");
  out.line(head);
  out.line(rule);
}

// The converged reference DF per point.
std::vector<double> references(const Args& args) {
  std::vector<double> refs;
  for (const auto& p : args.points) {
    Solver ref_solver;  // adams / fixed_point, kinks on, the transient at the reference's tolerance
    ref_solver.transient_tolerance_factor = 1.0;
    const auto r = simulate(config_for(p), {p.rpm, p.torque}, options_for(ref_solver, args.ref_rtol, args.ref_atol));
    refs.push_back(r.df);
  }
  return refs;
}

std::string point_row(const Point& p, const Measurement& m, double ref) {
  const auto& st = m.result.stats;
  return "| " + p.label() + " | " + fmt(m.rtol, "%.0e") + " | " + fmt(m.atol, "%.0e") + " | " +
         fmt(m.time_s * 1e3, "%.1f") + " | " + fmt(1.0 / m.time_s, "%.1f") + " | " + std::to_string(st.steps) +
         " | " + std::to_string(st.rhs_evals) + " | " + std::to_string(st.root_returns) + " | " +
         std::to_string(st.kink_roots) + " | " + std::to_string(st.contact_events) + " | " +
         fmt(m.time_s / mesh_periods(m.result) * 1e6, "%.1f") + " | " + fmt(m.result.df, "%.9f") + " | " +
         fmt(ref, "%.9f") + " | " + fmt(m.rel_err, "%.1e") + " |";
}

// The benchmark points at --rtol or tuned; returns the rtol used at every point that ran.
std::vector<double> benchmark_points(const Args& args, const std::vector<double>& refs, Output& out) {
  std::vector<double> picked_rtol;
  table_head(out,
             std::string("### Benchmark points (") + args.solver.name() +
                 (args.tune ? ", rtol tuned to DF error <= " + fmt(args.target) : ", rtol " + fmt(args.rtol)) + ")",
             "| point | rtol | atol | time/point (ms) | points/s | steps | RHS evals | root returns | kink roots | "
             "contact events | us per mesh period | DF | DF ref | DF rel. error |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
  for (std::size_t i = 0; i < args.points.size(); ++i) {
    const auto& p = args.points[i];
    std::vector<Measurement> ladder;
    Measurement m = args.tune ? tune(p, args.solver, refs[i], args.target, args.repeat, args.min_time, kLadder.size(), &ladder)
                              : measure(p, args.solver, args.rtol, args.atol, refs[i], args.repeat, args.min_time);
    for (auto& l : ladder) {
      l.section = "ladder";
      out.row(l);
    }
    m.section = "point";
    out.row(m);
    if (!m.ok) {
      out.line("| " + p.label() + " | failed: " + m.error + " |||||||||||||");
      continue;
    }
    picked_rtol.push_back(m.rtol);
    out.line(point_row(p, m, refs[i]));
  }
  out.line("");
  return picked_rtol;
}

// --compare: every method / nonlinear solver / kink-root choice, tuned and at the default rtol.
void solver_comparison(const Args& args, const std::vector<double>& refs, Output& out) {
  const std::vector<Solver> solvers = {
      {IntegratorMethod::adams, NonlinearSolverKind::fixed_point, true},
      {IntegratorMethod::adams, NonlinearSolverKind::fixed_point, false},
      {IntegratorMethod::adams, NonlinearSolverKind::newton, true},
      {IntegratorMethod::adams, NonlinearSolverKind::newton, false},
      {IntegratorMethod::bdf, NonlinearSolverKind::newton, true},
      {IntegratorMethod::bdf, NonlinearSolverKind::newton, false},
      {IntegratorMethod::bdf, NonlinearSolverKind::fixed_point, true},
      {IntegratorMethod::bdf, NonlinearSolverKind::fixed_point, false},
  };
  table_head(out,
             "### Solver choice: time per point at matched accuracy (fastest rtol with DF error <= " + fmt(args.target) +
                 ") and at the default rtol 1e-8, atol 1e-10",
             "| point | solver | tuned rtol | time (ms) | steps | RHS evals | DF error | time at 1e-8 (ms) | steps at 1e-8 | "
             "DF error at 1e-8 |",
             "|---|---|---|---|---|---|---|---|---|---|");
  for (std::size_t i = 0; i < args.points.size(); ++i) {
    const auto& p = args.points[i];
    for (const auto& s : solvers) {
      Measurement t = tune(p, s, refs[i], args.target, args.repeat, args.min_time, 10);  // rtol down to 1e-10
      t.section = "compare_tuned";
      out.row(t);
      Measurement d = measure(p, s, 1e-8, 1e-10, refs[i], args.repeat, 0.0);
      d.section = "compare_default";
      out.row(d);
      const std::string tuned = t.ok ? fmt(t.rtol, "%.0e") + " | " + fmt(t.time_s * 1e3, "%.1f") + " | " +
                                           std::to_string(t.result.stats.steps) + " | " +
                                           std::to_string(t.result.stats.rhs_evals) + " | " + fmt(t.rel_err, "%.1e")
                                     : "none | n/a | | | ";
      const std::string dflt = d.ok ? fmt(d.time_s * 1e3, "%.1f") + " | " + std::to_string(d.result.stats.steps) + " | " +
                                          fmt(d.rel_err, "%.1e")
                                    : "failed | | ";
      out.line("| " + p.label() + " | " + s.name() + " | " + tuned + " | " + dflt + " |");
    }
  }
  out.line("");
}

// Totals of one sweep run over its points.
struct SweepTotals {
  int failed = 0, not_periodic = 0, extra_revs = 0;
  long steps = 0;
  double periods = 0;
};

SweepTotals sweep_totals(const std::vector<SweepOutcome>& res) {
  SweepTotals s;
  for (const auto& r : res) {
    if (!r.ok) { ++s.failed; continue; }
    s.steps += r.result.stats.steps;
    s.periods += mesh_periods(r.result);
    s.not_periodic += r.result.periodic ? 0 : 1;
    s.extra_revs += r.result.extra_revolutions;
  }
  return s;
}

// One sweep on `threads` threads: its table row and CSV row; returns its wall time.
double sweep_on(const Args& args, const std::vector<SweepTask>& tasks, const SimulationOptions& o, int threads,
                double t1, Output& out) {
  const double cpu0 = process_cpu_s();
  const auto t0 = Clock::now();
  const auto res = run_tasks(tasks, o, threads);
  const double wall = seconds_since(t0);
  const double cpu = process_cpu_s() - cpu0;
  // CPU time / (threads x wall): below ~0.9 the threads did not get their cores (other load)
  const double utilisation = cpu / (threads * wall);
  const SweepTotals s = sweep_totals(res);
  if (threads == 1) t1 = wall;
  const double eff = std::isnan(t1) ? NAN : t1 / (threads * wall);
  std::ostringstream os;
  os.precision(10);
  os << "sweep,\"" << args.sweep << " speeds " << args.sweep_lo << ".." << args.sweep_hi << " rpm\",\""
     << args.solver.name() << ", threads " << threads << "\"," << o.rtol << "," << o.atol << "," << (s.failed == 0 ? 1 : 0)
     << "," << wall << "," << args.sweep / wall << "," << s.steps << ",,,,,,,," << s.periods << ","
     << wall * threads / s.periods * 1e6 << ",,,,1,parallel_efficiency," << eff << "," << utilisation;
  out.csv.push_back(os.str());
  out.line("| " + std::to_string(threads) + " | " + fmt(wall, "%.2f") + " | " + fmt(args.sweep / wall, "%.1f") + " | " +
           fmt(t1 / wall, "%.2f") + " | " + (std::isnan(eff) ? "n/a" : fmt(100 * eff, "%.1f") + " %") + " | " +
           std::to_string(s.failed) + " | " + std::to_string(s.steps) + " | " + std::to_string(s.extra_revs) + " (" +
           std::to_string(s.not_periodic) + " points still not periodic) | " +
           fmt(wall * threads / s.periods * 1e6, "%.1f") + " | " + fmt(100 * utilisation, "%.0f") + " % |");
  for (std::size_t i = 0; i < res.size(); ++i)
    if (!res[i].ok && threads == args.sweep_threads.front())
      out.line("  - failed at " + fmt(tasks[i].op.rpm) + " rpm: " + res[i].error);
  return wall;
}

// --sweep N: N speeds on each of --sweep-threads, at --sweep-rtol or the tightest rtol picked.
void speed_sweep(const Args& args, const std::vector<double>& picked_rtol, Output& out) {
  double rtol = args.sweep_rtol;
  if (rtol <= 0) rtol = picked_rtol.empty() ? args.rtol : *std::min_element(picked_rtol.begin(), picked_rtol.end());
  const double atol = rtol * 1e-2;
  std::vector<SweepTask> tasks;
  ModelConfig c;
  c.mesh.exponent = args.sweep_exponent;
  for (int i = 0; i < args.sweep; ++i) {
    const double rpm = args.sweep > 1 ? args.sweep_lo + (args.sweep_hi - args.sweep_lo) * i / (args.sweep - 1) : args.sweep_lo;
    tasks.push_back({c, {rpm, args.sweep_torque}});
  }
  const SimulationOptions o = options_for(args.solver, rtol, atol);
  table_head(out,
             "### Sweep: " + std::to_string(args.sweep) + " speeds " + fmt(args.sweep_lo, "%g") + ".." +
                 fmt(args.sweep_hi, "%g") + " rpm at " + fmt(args.sweep_torque, "%g") + " N m, n " +
                 fmt(args.sweep_exponent, "%g") + ", " + args.solver.name() + ", rtol " + fmt(rtol, "%.0e") +
                 ", atol " + fmt(atol, "%.0e") + " (run_tasks)",
             "| threads | wall (s) | points/s | speed-up | parallel efficiency t1/(p tp) | failed points | "
             "steps (all points) | extra revolutions (not periodic after one) | us per mesh period (CPU) | "
             "CPU time / (threads x wall) |",
             "|---|---|---|---|---|---|---|---|---|---|");
  double t1 = NAN;
  for (int threads : args.sweep_threads) {
    const double wall = sweep_on(args, tasks, o, threads, t1, out);
    if (threads == 1) t1 = wall;
  }
  out.line("");
}

// Write text to path; false when it cannot be written.
bool write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  return static_cast<bool>(f);
}

// Write --csv and --md when given; false (with a message) when one cannot be written.
bool write_outputs(const Args& args, const Output& out) {
  std::string csv = std::string(kCsvHeader) + "\n";
  for (const auto& r : out.csv) csv += r + "\n";
  for (const auto& [path, text] : {std::make_pair(args.csv, csv), std::make_pair(args.md, out.md.str())}) {
    if (!path.empty() && !write_text(path, text)) {
      std::cerr << "gearcore_bench: cannot write " << path << "\n";
      return false;
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  Output out;
  out.quiet = args.quiet;
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));

  if (args.grid) {
    accuracy_grid(args, out);
    return args.md.empty() || write_text(args.md, out.md.str()) ? 0 : 1;
  }
  if (args.profile) {
    profile_points(args);
    return 0;
  }
  const std::vector<double> refs = references(args);
  out.line("## gearcore C++ core (gearcore_bench)");
  out.line("");
  out.line("Reference DF: gearcore at rtol " + fmt(args.ref_rtol) + ", atol " + fmt(args.ref_atol) +
           " (adams/fixed_point, kink roots on). Hardware threads: " + std::to_string(hw) + ".");
  out.line("");
  std::vector<double> picked_rtol;
  if (args.run_points) picked_rtol = benchmark_points(args, refs, out);
  if (args.compare) solver_comparison(args, refs, out);
  if (args.sweep > 0) speed_sweep(args, picked_rtol, out);
  return write_outputs(args, out) ? 0 : 1;
}
