#include "gearcore/sweep.hpp"

#include <thread>

namespace gearcore {

std::vector<SweepOutcome> run_tasks(const std::vector<SweepTask>& tasks, const SimulationOptions& options, int threads,
                                    const std::atomic<bool>* cancel) {
  std::vector<SweepOutcome> out(tasks.size());
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min<int>(threads, static_cast<int>(std::max<std::size_t>(1, tasks.size())));
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (;;) {
      if (cancel && cancel->load()) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= tasks.size()) return;
      try {
        out[i].result = simulate(tasks[i].config, tasks[i].op, options);
        out[i].ok = true;
      } catch (const std::exception& e) {
        out[i].error = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  return out;
}

}  // namespace gearcore
