// Config files (--config FILE, OUT/config.json): applied over the defaults as `nerf train` does,
// and a configuration that is accepted passes its checks and survives a round trip through JSON.
#include "fuzz/fuzz_target.h"
#include "pipeline/config.h"

namespace {

void FuzzConfig(const std::string& bytes) {
  nerf::PipelineConfig config;
  nerf::ApplyConfigText(bytes, "fuzz/config.json", &config);
  nerf::PipelineConfig again;
  nerf::ApplyConfigJson(nerf::ConfigToJson(config), "round trip", &again);
  FUZZ_CHECK(nerf::ConfigToJson(again) == nerf::ConfigToJson(config));
}

}  // namespace

NERF_FUZZ_TARGET(FuzzConfig)
