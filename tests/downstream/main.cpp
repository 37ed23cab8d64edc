// Builds two small forest worlds on the CPU through the installed aerobatch package; exits 0
// iff the batch holds both.
#include <cstdio>
#include <exception>

#include "envs/world_batch.h"

int main() {
  try {
    aerobatch::WorldSpec spec;
    spec.family = aerobatch::Family::kForest;
    spec.shape = {16, 16, 8};  // 0.5 m voxels: 7.5 x 7.5 x 3.5 m, room for the 1 m clearance
    const aerobatch::WorldBatch batch =
        aerobatch::WorldBatch::generate(aerobatch::Backend::kCpu, spec, 0, 2);
    std::printf("aerobatch downstream: generated %lld forest worlds of 16 x 16 x 8 voxels\n",
                static_cast<long long>(batch.size()));
    return batch.size() == 2 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aerobatch downstream: %s\n", e.what());
    return 1;
  }
}
