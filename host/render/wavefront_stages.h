// Stage names of the wavefront pipeline grouped as the paper's Table 3 columns.
#pragma once

#include <string>

namespace spmmrt {

// "ray tracing" (generate, intersect, shade, occlusion, accumulate), "basis" (SPMM texel,
// expand, the per-model basis kernels and the sum), "residual" (view and light slots, PCA
// residual), or "" for a stage that is not a wavefront stage (resolve, clear, megakernel).
const char* wavefront_stage_group(const std::string& stage);

}  // namespace spmmrt
