#include "nerf/cameras/camera_refinement.h"

#include <algorithm>

#include "util/error.h"

namespace nerf {

Ray<float> CorrectedCameraRay(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam, double i, double j,
                              const RaySpace& space, const double* p) {
  // CameraRay of the corrected camera: CorrectedRayFunctor's value, without its Jet machinery.
  return CastRay<float>(CameraRay(CorrectedCamera(camera, p[6]), CorrectedPose(world_from_cam, p), i, j, space));
}

Eigen::Matrix4d CorrectedPose(const Eigen::Matrix4d& world_from_cam, const double* p) {
  double rotation[9];  // column-major
  ceres::AngleAxisToRotationMatrix(p, rotation);
  const Eigen::Map<const Eigen::Matrix3d> correction(rotation);
  Eigen::Matrix4d pose = world_from_cam;
  pose.block<3, 3>(0, 0) = correction * world_from_cam.block<3, 3>(0, 0);
  for (int k = 0; k < 3; ++k) pose(k, 3) += p[3 + k];
  return pose;
}

PinholeCamera CorrectedCamera(const PinholeCamera& camera, double phi) {
  PinholeCamera out = camera;
  out.fx *= std::exp(phi);
  out.fy *= std::exp(phi);
  return out;
}

void CameraRefinementOptions::Check() const {
  CheckOptionValues(*this);
  CheckInput(
      good_poses_check_step == 0 || good_poses_resume_step == 0 || good_poses_resume_step >= good_poses_check_step,
      "fast.cameras.good_poses_resume_step", "must not come before good_poses_check_step (", good_poses_check_step,
      "), not ", good_poses_resume_step);
}

CameraCorrections::CameraCorrections(int n_cameras, const CameraRefinementOptions& options)
    : n_cameras_(n_cameras),
      options_((options.Check(), options)),
      params_(6 * n_cameras + 1, 0.0f),
      grads_(params_.size(), 0.0),
      update_grads_(params_.size(), 0.0),
      grads_float_(params_.size(), 0.0f),
      adam_(params_.size(), AdamOptions{0.9, 0.99, 1e-15}) {}

void CameraCorrections::CameraParams(int k, double* p) const {
  for (int i = 0; i < 6; ++i) p[i] = params_[6 * k + i];
  p[6] = params_.back();
}

void CameraCorrections::ZeroGradient() { std::fill(grads_.begin(), grads_.end(), 0.0); }

void CameraCorrections::AddGradient(int k, const double* d_p) {
  for (int i = 0; i < 6; ++i) grads_[6 * k + i] += d_p[i];
  grads_.back() += d_p[6];
}

void CameraCorrections::AddFlatGradient(const double* d_params) {
  for (size_t i = 0; i < grads_.size(); ++i) grads_[i] += d_params[i];
}

bool CameraCorrections::GradientIsFinite() const {
  for (double g : grads_) {
    if (!std::isfinite(g)) return false;
  }
  return true;
}

double CameraCorrections::LearningRate(double progress) const {
  const double ramp = options_.warmup_updates > 0
                          ? std::min(1.0, static_cast<double>(adam_.step() + 1) / options_.warmup_updates)
                          : 1.0;
  return ramp * options_.learning_rate * std::pow(options_.final_lr_factor, std::clamp(progress, 0.0, 1.0));
}

bool CameraCorrections::Step(double progress, int rays) {
  for (size_t i = 0; i < grads_.size(); ++i) update_grads_[i] += grads_[i];
  update_rays_ += rays;
  if (update_rays_ < static_cast<long long>(options_.rays_per_camera) * n_cameras_) return false;
  for (size_t i = 0; i < grads_.size(); ++i) grads_float_[i] = static_cast<float>(update_grads_[i]);
  std::fill(update_grads_.begin(), update_grads_.end(), 0.0);
  update_rays_ = 0;
  if (!options_.refine_focal) grads_float_.back() = 0.0f;
  const float focal_before = params_.back();
  tau_before_.resize(3 * n_cameras_);
  for (int k = 0; k < n_cameras_; ++k) {
    for (int i = 0; i < 3; ++i) tau_before_[3 * k + i] = params_[6 * k + 3 + i];
  }
  adam_.Step(LearningRate(progress), grads_float_.data(), params_.data());
  params_.back() = focal_before + static_cast<float>(options_.focal_lr_factor) * (params_.back() - focal_before);
  if (options_.translation_lr_factor != 1) {
    const float factor = static_cast<float>(options_.translation_lr_factor);
    for (int k = 0; k < n_cameras_; ++k) {
      for (int i = 0; i < 3; ++i) {
        float& tau = params_[6 * k + 3 + i];
        tau = tau_before_[3 * k + i] + factor * (tau - tau_before_[3 * k + i]);
      }
    }
  }
  if (n_cameras_ < 2) return true;
  double mean[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < n_cameras_; ++k) {
    for (int i = 0; i < 6; ++i) mean[i] += params_[6 * k + i];
  }
  for (int k = 0; k < n_cameras_; ++k) {
    for (int i = 0; i < 6; ++i) params_[6 * k + i] -= static_cast<float>(mean[i] / n_cameras_);
  }
  return true;
}

void CameraCorrections::Reset() {
  std::fill(params_.begin(), params_.end(), 0.0f);
  std::fill(update_grads_.begin(), update_grads_.end(), 0.0);
  update_rays_ = 0;
  adam_.Reset();
}

std::vector<float> CoarseToFineWeights(int levels, double progress, double end) {
  if (end <= 0 || progress >= end) return {};
  const double alpha = (levels - 1) * std::max(0.0, progress) / end;
  std::vector<float> weights(levels);
  for (int l = 0; l < levels; ++l) {
    const double open = std::clamp(alpha - l + 1, 0.0, 1.0);
    weights[l] = static_cast<float>((1 - std::cos(M_PI * open)) / 2);
  }
  return weights;
}

void CameraCorrections::SaveState(const std::string& prefix, Checkpoint* checkpoint) const {
  SaveOptimisedBlock(prefix, params_.data(), params_.size(), adam_, checkpoint);
  checkpoint->SetInteger(prefix + ".update_rays", update_rays_);
  const std::vector<float> gradient(update_grads_.begin(), update_grads_.end());
  checkpoint->SetTensor(prefix + ".update_gradient", gradient.data(), gradient.size());
}

void CameraCorrections::LoadState(const Checkpoint& checkpoint, const std::string& prefix) {
  LoadOptimisedBlock(checkpoint, prefix, params_.size(), params_.data(), &adam_);
  update_rays_ = checkpoint.Integer(prefix + ".update_rays");
  CheckInput(update_rays_ >= 0, "checkpoint", prefix, ".update_rays is ", update_rays_);
  const std::vector<float>& gradient = checkpoint.Tensor(prefix + ".update_gradient", update_grads_.size());
  std::copy(gradient.begin(), gradient.end(), update_grads_.begin());
}

void CameraCorrections::LoadLegacyUpdateState(const float* in) {
  adam_.set_step(static_cast<int64_t>(in[0]));
  update_rays_ = static_cast<long long>(in[1]);
  for (size_t i = 0; i < update_grads_.size(); ++i) update_grads_[i] = in[kUpdateStateHeader + i];
}

}  // namespace nerf

namespace nerf {

double MeanRotationCorrectionDeg(const CameraCorrections& corrections) {
  double rotation = 0;
  const int n = corrections.n_cameras();
  for (int k = 0; k < n; ++k) {
    double p[kCameraParams];
    corrections.CameraParams(k, p);
    rotation += Eigen::Vector3d(p[0], p[1], p[2]).norm();
  }
  return rotation / std::max(n, 1) * 180.0 / M_PI;
}

std::string DescribeCorrections(const CameraCorrections& corrections) {
  double translation = 0;
  const int n = corrections.n_cameras();
  for (int k = 0; k < n; ++k) {
    double p[kCameraParams];
    corrections.CameraParams(k, p);
    translation += Eigen::Vector3d(p[3], p[4], p[5]).norm();
  }
  return StrCat("cameras refined (", n, " views: mean correction ", MeanRotationCorrectionDeg(corrections), " deg, ",
                translation / std::max(n, 1), " scene units; focal x", std::exp(corrections.focal_log_scale()), ")");
}

}  // namespace nerf
