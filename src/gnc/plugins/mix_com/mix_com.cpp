// Example SCI plugin: mix_com, a mixer that uses the full 6×12 thruster effectiveness about the
// estimated centre of mass (Section 2.3.3) instead of the body-origin mixing matrix M of
// mix_simple, and scales the whole command down when a thruster saturates, so the applied
// wrench keeps the commanded direction.
//
// Why: with the centre of mass off the geometric centre by c, a pure force F mixed with M
// produces the undesired torque −c × F (2.3.3); here the pair forces solve E_pairs(c) x = w
// exactly. For back-to-back pairs the columns of a pair are opposite (E_a = −E_b), so the
// wrench fixes every pair force x_i = f_a − f_b, and firing one thruster of each pair
// (f_a + f_b = |x_i|) is also the minimum-propellant solution.
//
// Built in-tree by src/gnc/plugins/CMakeLists.txt; cmake/plugin_template shows the same out of tree.
#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/gnc/thruster_output.hpp"
#include "spheres/sci/plugin.hpp"

namespace {

using namespace spheres;
using namespace spheres::sci;

class MixCom final : public MixerModule {
 public:
  explicit MixCom(const ParamValues& p) : output_(p.integer("min_pulse_ms")), offset_(p.vec3("com_offset")) {}
  void reset() override { output_.reset(); }

  void step(MixerContext& c) override {
    const VehicleModel& v = c.vehicle();
    const Vec3 com = v.center_of_mass + offset_;
    // Pair columns of the 6×12 effectiveness about the centre of mass, per newton.
    const Effectiveness e = gnc::effectiveness(v, 1.0, com);
    Mat6 pairs;
    for (int i = 0; i < kPairCount; ++i) pairs.col(i) = e.col(v.pairs[static_cast<std::size_t>(i)].positive - 1);
    Vec6 x = pairs.partialPivLu().solve(gnc::body_wrench(c.estimate().attitude, c.control()));
    const double f_max = gnc::ThrusterOutput::saturation_force(v, c.control_period());
    const double peak = x.cwiseAbs().maxCoeff();
    if (peak > f_max) x *= f_max / peak;  // keep the wrench's direction
    // The library's output stage: pulse modulation, saturation, hold-open (thruster_output.hpp).
    c.set_on_times(output_.on_times(gnc::split_pairs(v, x), v, c.control_period()));
  }

 private:
  gnc::ThrusterOutput output_;
  Vec3 offset_;
};

void register_modules(Registry& registry) {
  registry.add(module_info<MixCom>(
      "mix_com", "mixer about the estimated centre of mass, direction-preserving saturation (2.3.3)",
      {ParamDecl::integer("min_pulse_ms", "ms", 0, 1000, "on-times shorter than this are not fired"),
       ParamDecl::vector("com_offset", 3, "m", -0.05, 0.05, "estimated centre of mass minus the vehicle file's")
           .with_default_vector({0.0, 0.0, 0.0})}));
}

}  // namespace

SPHERES_SCI_PLUGIN(register_modules)
