#include "pipeline/config.h"

#include <limits>
#include <set>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {
using json = nlohmann::json;

template <typename Visitor>
void VisitFastConfig(Visitor& f, FastModelConfig* m) {
  f.Object("grid", [&](Visitor& g) {
    g("levels", &m->field.grid.levels, 1, 32);
    g("features", &m->field.grid.features, 1, 8);
    g("log2_table_size", &m->field.grid.log2_table_size, 4, 24);
    g("base_resolution", &m->field.grid.base_resolution, 2, 1 << 16);
    g("finest_resolution", &m->field.grid.finest_resolution, 2, 1 << 20);
  });
  f("density_hidden", &m->field.density_hidden, 1, 1024);
  f("density_outputs", &m->field.density_outputs, 1, 256);
  f("colour_hidden", &m->field.colour_hidden, 1, 1024);
  f("colour_hidden_layers", &m->field.colour_hidden_layers, 0, 16);
  f("bf16_mlp", &m->field.bf16_mlp);
  f.Object("occupancy", [&](Visitor& o) {
    o("resolution", &m->occupancy.resolution, 1, 512);
    o("decay", &m->occupancy.decay, 0, 1);
    o("opacity_threshold", &m->occupancy.opacity_threshold, 0, 1);
    o("update_interval", &m->occupancy.update_interval, 1, 1e6);
    o("warmup_updates", &m->occupancy.warmup_updates, 0, 1e6);
    o("update_stride", &m->occupancy.update_stride, 1, 1024);
  });
  f("marching_steps", &m->marching_steps, 16, 1 << 16);
  f("ndc_depth_steps", &m->ndc_depth_steps, 16, 1 << 16);
  f("outer_lattice_scale", &m->outer_lattice_scale, 1, 64);
  f("max_samples_per_ray", &m->max_samples_per_ray, 1, 1 << 16);
  f("batch_samples", &m->batch_samples, 1024, 1 << 24);
  f("initial_batch_rays", &m->initial_batch_rays, 1, 1 << 20);
  f("max_batch_rays", &m->max_batch_rays, 1, 1 << 22);
  f("learning_rate", &m->learning_rate, 0, 10);
  f("lrate_decay", &m->lrate_decay, 1e-6, 1e9);
  f("budget_decay", &m->budget_decay, 1e-6, 1);
  f("adam_beta1", &m->adam_beta1, 0, 1);
  f("adam_beta2", &m->adam_beta2, 0, 1);
  f("adam_epsilon", &m->adam_epsilon, 1e-30, 1);
  f("min_transmittance", &m->min_transmittance, 0, 1);
  f("random_background", &m->random_background);
  f("random_background_opaque", &m->random_background_opaque);
  f("distortion_weight", &m->distortion_weight, 0, 1e3);
  f("distortion_weight_ndc", &m->distortion_weight_ndc, 0, 1e3);
  f("distortion_weight_360", &m->distortion_weight_360, 0, 1e3);
  f("distortion_start_step", &m->distortion_start_step, 0, 1e9);
  f("refine_cameras", &m->refine_cameras);
  f.Object("cameras", [&](Visitor& c) {
    c("learning_rate", &m->cameras.learning_rate, 1e-9, 1);
    c("final_lr_factor", &m->cameras.final_lr_factor, 1e-9, 1);
    c("start_step", &m->cameras.start_step, 0, 1e9);
    c("refine_focal", &m->cameras.refine_focal);
    c("max_rays", &m->cameras.max_rays, 1, 1 << 22);
    c("rays_per_camera", &m->cameras.rays_per_camera, 1, 1 << 22);
  });
  f("pose_fit_steps", &m->pose_fit_steps, 1, 1e6);
  f("pose_fit_rays", &m->pose_fit_rays, 1, 1 << 20);
}

// nerf-pytorch's option names.
template <typename Visitor>
void VisitSeedConfig(Visitor& n, NerfModelConfig* m, TrainOptions* t) {
  n("multires", &m->position.num_frequencies, 0, 32);
  n("multires_views", &m->direction.num_frequencies, 0, 32);
  n("netdepth", &m->depth, 1, 64);
  n("netwidth", &m->width, 2, 4096);
  n("netdepth_fine", &m->depth_fine, 1, 64);
  n("netwidth_fine", &m->width_fine, 2, 4096);
  n("use_viewdirs", &m->use_viewdirs);
  n("N_samples", &m->n_samples, 2, 4096);
  n("N_importance", &m->n_importance, 0, 4096);
  n("lindisp", &m->lindisp);
  n("raw_noise_std", &m->raw_noise_std, 0, 1e3);
  n("N_rand", &t->batch_rays, 1, 1 << 20);
  n("lrate", &t->learning_rate, 0, 10);
  n("lrate_decay", &t->lrate_decay, 1e-6, 1e9);
  n("no_batching", &t->no_batching);
  n("precrop_iters", &t->precrop_iters, 0, 1e9);
  n("precrop_frac", &t->precrop_frac, 0, 1);
  n("chunk_rays", &t->chunk_rays, 1, 1 << 16);
}

// Visits every option once, so that reading and writing cannot drift apart. `v(key, &field, lo, hi)`
// for numbers, `v(key, &field)` for strings and booleans, `v.Object(key, fn)` for a nested object.
template <typename Visitor>
void VisitConfig(Visitor& v, PipelineConfig* c) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  v("model", &c->model);
  v("llff_downsample", &c->llff_downsample, 0, 64);
  v("blender_half_res", &c->blender_half_res);
  v("blender_test_skip", &c->blender_test_skip, 1, 1000);
  v("ndc", &c->ndc);
  v("white_background", &c->white_background);
  v("contract", &c->contract);
  v("bd_factor", &c->bd_factor, 1e-3, 100);
  v("minutes", &c->minutes, 0, 1e6);
  v("steps", &c->steps, 0, 1e9);
  v("eval_every_seconds", &c->eval_every_seconds, 1, kInf);
  v("eval_views", &c->eval_views, 0, 10000);
  v("checkpoint_every_seconds", &c->checkpoint_every_seconds, 1, kInf);
  v("seed", &c->seed, 0, 1e18);
  v.Object("fast", [&](Visitor& f) { VisitFastConfig(f, &c->fast); });
  v.Object("nerf", [&](Visitor& n) { VisitSeedConfig(n, &c->nerf, &c->nerf_train); });
}

class JsonReader {
 public:
  JsonReader(const json& object, std::string where) : object_(object), where_(std::move(where)) {
    if (!object_.is_object()) throw InputError(StrCat(where_, ": expected a JSON object"));
  }
  template <typename T>
  void operator()(const std::string& key, T* value, double lo, double hi) {
    seen_.insert(key);
    if (!object_.contains(key)) return;
    const json& v = object_[key];
    if (!v.is_number()) throw InputError(StrCat(where_, ".", key, ": expected a number"));
    const double x = v.get<double>();
    if (!(x >= lo && x <= hi)) {
      throw InputError(StrCat(where_, ".", key, ": ", x, " is out of range [", lo, ", ", hi, "]"));
    }
    if constexpr (std::is_integral_v<T>) {
      if (x != static_cast<double>(static_cast<int64_t>(x))) {
        throw InputError(StrCat(where_, ".", key, ": expected an integer, got ", x));
      }
    }
    *value = static_cast<T>(x);
  }
  void operator()(const std::string& key, std::string* value) {
    seen_.insert(key);
    if (!object_.contains(key)) return;
    if (!object_[key].is_string()) throw InputError(StrCat(where_, ".", key, ": expected a string"));
    *value = object_[key].get<std::string>();
  }
  void operator()(const std::string& key, bool* value) {
    seen_.insert(key);
    if (!object_.contains(key)) return;
    if (!object_[key].is_boolean()) throw InputError(StrCat(where_, ".", key, ": expected true or false"));
    *value = object_[key].get<bool>();
  }
  template <typename F>
  void Object(const std::string& key, F&& visit) {
    seen_.insert(key);
    if (!object_.contains(key)) return;
    JsonReader nested(object_[key], StrCat(where_, ".", key));
    visit(nested);
    nested.Finish();
  }
  void Finish() const {
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      if (!seen_.count(it.key())) throw InputError(StrCat(where_, ": unknown option '", it.key(), "'"));
    }
  }

 private:
  const json& object_;
  std::string where_;
  std::set<std::string> seen_;
};

class JsonWriter {
 public:
  explicit JsonWriter(json* out) : out_(out) {}
  template <typename T>
  void operator()(const std::string& key, T* value, double, double) { (*out_)[key] = *value; }
  void operator()(const std::string& key, std::string* value) { (*out_)[key] = *value; }
  void operator()(const std::string& key, bool* value) { (*out_)[key] = *value; }
  template <typename F>
  void Object(const std::string& key, F&& visit) {
    json nested = json::object();
    JsonWriter writer(&nested);
    visit(writer);
    (*out_)[key] = nested;
  }

 private:
  json* out_;
};

}  // namespace

void PipelineConfig::Check() const {
  if (model != "fast" && model != "nerf") {
    throw InputError(StrCat("model: expected fast or nerf, got '", model, "'"));
  }
  ParseToggle(ndc, "ndc");
  ParseToggle(white_background, "white_background");
  ParseToggle(contract, "contract");
  if (minutes > 0 && steps > 0) throw InputError("give either minutes or steps, not both");
  fast.Check();
  try {
    nerf.Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(StrCat("nerf: ", e.what()));
  }
  nerf_train.Check();
}

void ApplyConfigJson(const json& object, const std::string& source, PipelineConfig* config) {
  JsonReader reader(object, source);
  VisitConfig(reader, config);
  reader.Finish();
  config->fast.seed = config->seed;
  config->nerf_train.seed = config->seed;
}

json ConfigToJson(const PipelineConfig& config) {
  json out = json::object();
  JsonWriter writer(&out);
  PipelineConfig copy = config;
  VisitConfig(writer, &copy);
  return out;
}

PipelineConfig LoadConfigFile(const std::string& path) {
  json object;
  try {
    object = json::parse(ReadFileToString(path));
  } catch (const json::exception& e) {
    throw InputError(StrCat(path, ": invalid JSON (", e.what(), ")"));
  }
  PipelineConfig config;
  ApplyConfigJson(object, path, &config);
  return config;
}

void ApplySeedModelDefaults(SceneKind kind, PipelineConfig* config) {
  // configs/fern.txt and configs/lego.txt of nerf-pytorch.
  NerfModelConfig& m = config->nerf;
  TrainOptions& t = config->nerf_train;
  m.n_samples = 64;
  m.n_importance = kind == SceneKind::kSynthetic ? 128 : 64;
  m.use_viewdirs = true;
  m.raw_noise_std = kind == SceneKind::kSynthetic ? 0.0 : 1.0;
  t.batch_rays = 1024;
  t.lrate_decay = kind == SceneKind::kSynthetic ? 500 : 250;
  t.no_batching = kind == SceneKind::kSynthetic;
  t.precrop_iters = kind == SceneKind::kSynthetic ? 500 : 0;
  t.precrop_frac = 0.5;
}

}  // namespace nerf
