// Is omega's error bar honest on the emulated rig? For one sweep point (steel, A = 0.026 mm,
// f = 170 Hz, fluidized) run with many seeds, compare the spread of the omega estimates with the
// mean reported standard error, for several dwell times. A ratio near 1 is an honest bar.
// Usage: rheovane_omega_error_honesty [SEEDS]
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/sim/rig_factory.hpp"

using namespace rheovane;

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 40;
  std::printf("| dwell (s) | seeds | mean omega (rad/s) | spread of omega | mean reported se | se / spread | converged |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|\n");
  static std::array<hal::Sample, 1 << 17> buf;
  for (double dwell : {1.0, 2.0, 10.0, 30.0}) {
    std::vector<double> w, se;
    int converged = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      const auto scene = sim::parse_scene("[scene]\nmodel='surrogate'\nseed=" + std::to_string(seed) + "\n", "bench");
      auto rig = sim::make_virtual_rig(scene);
      rig->shaker().set_sine(170, 0.026e-3);
      rig->motor().set_voltage(3);
      rig->motor().set_output(true);
      rig->clock().wait_until(2.0);
      rig->angle().read(buf);
      rig->clock().wait_until(2.0 + dwell);
      const auto r = rig->angle().read(buf);
      analysis::Series s;
      for (std::uint32_t i = 0; i < r.count; ++i) {
        s.t.push_back(buf[i].t_s);
        s.v.push_back(buf[i].value);
      }
      const auto e = analysis::estimate_omega(s);
      w.push_back(e.omega_rad_s);
      se.push_back(e.stderr_rad_s);
      converged += e.stderr_converged;
    }
    double m = 0, v = 0, mse = 0;
    for (double x : w) m += x;
    m /= static_cast<double>(w.size());
    for (double x : w) v += (x - m) * (x - m);
    v /= static_cast<double>(w.size() - 1);
    for (double x : se) mse += x;
    mse /= static_cast<double>(se.size());
    std::printf("| %.0f | %d | %.5f | %.5f | %.5f | %.2f | %d/%d |\n", dwell, seeds, m, std::sqrt(v), mse,
                mse / std::sqrt(v), converged, seeds);
  }
}
