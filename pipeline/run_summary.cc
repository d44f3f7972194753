#include "pipeline/run_summary.h"

#include <sys/resource.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;
using json = nlohmann::json;

double PeakMemoryGiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1048576.0;
}

void WriteTrainingSummary(const std::string& train_dir, const TrainingSummary& summary) {
  json out;
  out["scene"] = summary.scene;
  out["curve"] = summary.curve_description;
  out["training_end"] = summary.training_end;
  for (const auto& [caption, file] : summary.progression) out["progression"].push_back({{"caption", caption}, {"image", file}});
  out["held_out"]["psnr"] = summary.held_out_psnr;
  out["held_out"]["ssim"] = summary.held_out_ssim;
  out["held_out"]["views"] = json::array();
  for (const HeldOutView& view : summary.held_out) {
    out["held_out"]["views"].push_back({{"name", view.name}, {"image", view.image}, {"psnr", view.psnr}, {"ssim", view.ssim}});
  }
  for (const StageTime& stage : summary.stages) out["stages"].push_back({{"name", stage.name}, {"seconds", stage.seconds}});
  out["peak_memory_gib"] = summary.peak_memory_gib;
  WriteStringAtomically((fs::path(train_dir) / "report" / "summary.json").string(), out.dump(2) + "\n");
}

ReportPage TrainingReportPage(const std::string& train_dir, const std::string& page_dir) {
  const fs::path report = fs::path(train_dir) / "report";
  const fs::path prefix = fs::relative(report, page_dir);
  auto link = [&](const std::string& file) { return (prefix / file).generic_string(); };
  const json summary = json::parse(ReadFileToString((report / "summary.json").string()));
  const json setup = json::parse(ReadFileToString((fs::path(train_dir) / "setup.json").string()));
  ReportPage page;
  page.title = "nerf: " + fs::path(setup.value("data", std::string())).filename().string();
  page.scene_summary = summary.value("scene", std::string());
  for (const json& choice : setup["choices"]) {
    page.setup.push_back({choice["name"].get<std::string>(), choice["value"].get<std::string>(),
                          choice["reason"].get<std::string>()});
  }
  page.curve_plot = link("psnr_vs_time.png");
  page.curve_data = link("metrics.csv");
  page.curve_description = summary.value("curve", std::string());
  page.training_end = summary.value("training_end", std::string());
  if (summary.contains("progression")) {
    for (const json& entry : summary["progression"]) {
      page.progression.emplace_back(entry["caption"].get<std::string>(), link(entry["image"].get<std::string>()));
    }
  }
  page.held_out_psnr = summary["held_out"]["psnr"].get<double>();
  page.held_out_ssim = summary["held_out"]["ssim"].get<double>();
  for (const json& view : summary["held_out"]["views"]) {
    page.held_out.push_back({view["name"].get<std::string>(), link(view["image"].get<std::string>()),
                             view["psnr"].get<double>(), view["ssim"].get<double>()});
  }
  if (fs::exists(report / "cameras.png")) page.cameras_plot = link("cameras.png");
  if (summary.contains("stages")) {
    for (const json& stage : summary["stages"]) page.stages.push_back({stage["name"].get<std::string>(), stage["seconds"].get<double>()});
  }
  page.peak_memory_gib = summary.value("peak_memory_gib", 0.0);
  return page;
}

}  // namespace nerf
