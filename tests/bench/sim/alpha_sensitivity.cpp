// Sensitivity of D and G to the unknown COM angles α2, α3, α4 (docs/model.md, "α").
// For each α_i in {±0.1, ±0.2} rad (others 0) prints the worst relative change over a grid of the
// joint ranges of diag(D) and of each G component (relative to max |G_i| over the grid), and the
// change of the holding torque at the reference digging pose.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "exc/sim/arm_model.hpp"

namespace {

using exc::sim::ArmModel;
using exc::sim::ArmParameters;
using exc::sim::Vec3;

template <typename F>
void for_grid(const ArmParameters& p, F&& f) {
  constexpr int kSteps = 10;
  for (int i = 0; i <= kSteps; ++i) {
    for (int j = 0; j <= kSteps; ++j) {
      for (int k = 0; k <= kSteps; ++k) {
        const auto lerp = [](const exc::sim::LinkParameters& l, int n) {
          return l.min_position_rad + (l.max_position_rad - l.min_position_rad) * n / kSteps;
        };
        f(Vec3{lerp(p.boom, i), lerp(p.stick, j), lerp(p.bucket, k)});
      }
    }
  }
}

}  // namespace

int main() {
  const ArmParameters base = exc::sim::parameter_set("rated-payload").value();
  const ArmModel model0(base);
  Vec3 g_max = Vec3::Zero();
  for_grid(base, [&](const Vec3& q) { g_max = g_max.cwiseMax(model0.gravity(q).cwiseAbs()); });
  const Vec3 pose{0.3, -1.6, -0.9};
  std::printf("set rated-payload; max|G| over the ranges: %.4g %.4g %.4g N m\n", g_max[0], g_max[1],
              g_max[2]);
  std::printf(
      "| alpha | value rad | max dD11 %% | max dD22 %% | max dD33 %% | max dG1 %% | "
      "max dG2 %% | max dG3 %% | dG at dig pose (N m) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  const std::array<const char*, 3> names{"alpha2 (boom)", "alpha3 (stick)", "alpha4 (bucket)"};
  for (std::size_t link = 0; link < 3; ++link) {
    for (const double alpha : {-0.2, -0.1, 0.1, 0.2}) {
      ArmParameters p = base;
      (link == 0 ? p.boom : (link == 1 ? p.stick : p.bucket)).com_angle_rad = alpha;
      const ArmModel model(p);
      Vec3 d_change = Vec3::Zero();
      Vec3 g_change = Vec3::Zero();
      for_grid(p, [&](const Vec3& q) {
        const Vec3 d0 = model0.inertia(q).diagonal();
        const Vec3 d1 = model.inertia(q).diagonal();
        d_change = d_change.cwiseMax(((d1 - d0).cwiseQuotient(d0)).cwiseAbs());
        g_change = g_change.cwiseMax((model.gravity(q) - model0.gravity(q)).cwiseAbs());
      });
      const Vec3 dg = model.gravity(pose) - model0.gravity(pose);
      std::printf("| %s | %+.1f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %+.3g %+.3g %+.3g |\n",
                  names[link], alpha, 100 * d_change[0], 100 * d_change[1], 100 * d_change[2],
                  100 * g_change[0] / g_max[0], 100 * g_change[1] / g_max[1],
                  100 * g_change[2] / g_max[2], dg[0], dg[1], dg[2]);
    }
  }
  std::printf("\n| set | D11 range | D22 range | D33 range | max abs G (boom, stick, bucket) |\n");
  std::printf("|---|---|---|---|---|\n");
  for (std::string_view name : exc::sim::parameter_set_names()) {
    const ArmParameters p = exc::sim::parameter_set(name).value();
    const ArmModel model(p);
    Vec3 d_min = Vec3::Constant(1e300);
    Vec3 d_max = Vec3::Zero();
    Vec3 g_abs = Vec3::Zero();
    for_grid(p, [&](const Vec3& q) {
      d_min = d_min.cwiseMin(model.inertia(q).diagonal());
      d_max = d_max.cwiseMax(model.inertia(q).diagonal());
      g_abs = g_abs.cwiseMax(model.gravity(q).cwiseAbs());
    });
    std::printf("| %.*s | %.4g - %.4g | %.4g - %.4g | %.4g - %.4g | %.4g, %.4g, %.4g |\n",
                static_cast<int>(name.size()), name.data(), d_min[0], d_max[0], d_min[1], d_max[1],
                d_min[2], d_max[2], g_abs[0], g_abs[1], g_abs[2]);
  }
  const Vec3 g_pose = model0.gravity(pose);
  std::printf("G at the dig pose (0.3, -1.6, -0.9), alpha = 0: %.4g %.4g %.4g N m\n", g_pose[0],
              g_pose[1], g_pose[2]);
  return 0;
}
