// rigid_aligned_rms (spheres/math/rigid_alignment.hpp): checked against rigid motions built here,
// a case solved by hand, and a mirror image no rotation can reach.
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/math/rigid_alignment.hpp"

using namespace spheres;

TEST_CASE("rigid_aligned_rms: a rotated and moved copy aligns exactly, and a perturbed one no worse than its perturbation",
          "[core][math]") {
  test::Random rnd(41);
  for (int trial = 0; trial < 20; ++trial) {
    const Mat3 r = theta(rnd.unit_quaternion());
    const Vec3 t = rnd.vec3(3.0);
    std::vector<Vec3> est, exact, perturbed;
    double e2 = 0.0;
    for (int i = 0; i < 6; ++i) {
      est.push_back(rnd.vec3(2.0));
      exact.push_back(r * est.back() + t);
      const Vec3 e = rnd.vec3(0.01);
      e2 += e.squaredNorm();
      perturbed.push_back(exact.back() + e);
    }
    CHECK(rigid_aligned_rms(est, exact) < 1e-12);
    // The motion that made them is one rigid alignment: the best cannot leave more than its error.
    CHECK(rigid_aligned_rms(est, perturbed) <= std::sqrt(e2 / 6.0) + 1e-15);
    CHECK(rigid_aligned_rms(est, perturbed) > 0.0);
  }
}

TEST_CASE("rigid_aligned_rms: the hand-solved pair, a mirror image and no points", "[core][math]") {
  // ±x onto ±1.1 y: a quarter turn about z maps the pair onto the line; each point stays 0.1 off.
  CHECK(rigid_aligned_rms({Vec3(1, 0, 0), Vec3(-1, 0, 0)}, {Vec3(0, 1.1, 0), Vec3(0, -1.1, 0)}) == Approx(0.1).epsilon(1e-12));
  // A tetrahedron and its mirror image in x = 0: only a reflection would match them, and a
  // reflection is not a rigid motion.
  const std::vector<Vec3> tet = {Vec3(1, 0, 0), Vec3(0, 2, 0), Vec3(0, 0, 3), Vec3(0.2, 0.3, 0.1)};
  std::vector<Vec3> mirror;
  for (const Vec3& p : tet) mirror.emplace_back(-p.x(), p.y(), p.z());
  CHECK(rigid_aligned_rms(tet, mirror) > 0.05);
  CHECK(rigid_aligned_rms({}, {}) == 0.0);
}
