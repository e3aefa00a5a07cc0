#include "vio/backend/backend_params.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "core/io/yaml.h"

namespace canopy::vio {
namespace {

using io::YamlDocument;
using io::YamlNode;

Status invalid(const std::string& name, const std::string& what) {
  return Status(StatusCode::kInvalidArgument, "backend params: " + name + " " + what);
}

Status positive(const std::string& name, double v) {
  return std::isfinite(v) && v > 0.0 ? Status::ok() : invalid(name, "must be positive and finite");
}

Status nonNegative(const std::string& name, double v) {
  return std::isfinite(v) && v >= 0.0 ? Status::ok() : invalid(name, "must be >= 0 and finite");
}

// One yaml key: how to read it into the params.
struct Entry {
  const char* section;
  const char* key;
  std::function<Status(const YamlDocument&, const YamlNode&, BackendParams*)> read;
};

Entry number(const char* section, const char* key, double BackendParams::*field) {
  return {section, key, [key, field](const YamlDocument& doc, const YamlNode& n, BackendParams* p) {
            Expected<double> v = doc.getDouble(n, key);
            if (!v.isOk()) return v.status();
            p->*field = *v;
            return Status::ok();
          }};
}

Entry integer(const char* section, const char* key, int BackendParams::*field) {
  return {section, key, [key, field](const YamlDocument& doc, const YamlNode& n, BackendParams* p) {
            Expected<long long> v = doc.getInt(n, key, std::numeric_limits<int>::min(),
                                               std::numeric_limits<int>::max());
            if (!v.isOk()) return v.status();
            p->*field = static_cast<int>(*v);
            return Status::ok();
          }};
}

Entry boolean(const char* section, const char* key, bool BackendParams::*field) {
  return {section, key, [key, field](const YamlDocument& doc, const YamlNode& n, BackendParams* p) {
            Expected<bool> v = doc.getBool(n, key);
            if (!v.isOk()) return v.status();
            p->*field = *v;
            return Status::ok();
          }};
}

std::vector<Entry> entries() {
  using P = BackendParams;
  std::vector<Entry> e = {
      number("imu", "accel_noise_inflation", &P::accel_noise_inflation),
      number("imu", "gyro_noise_inflation", &P::gyro_noise_inflation),
      number("imu", "accel_random_walk_inflation", &P::accel_random_walk_inflation),
      number("imu", "gyro_random_walk_inflation", &P::gyro_random_walk_inflation),
      number("imu", "max_gap_s", &P::imu_max_gap_s),
      number("imu", "gap_velocity_sigma", &P::imu_gap_velocity_sigma),
      number("imu", "gap_rotation_sigma", &P::imu_gap_rotation_sigma),
      number("keyframes", "interval_s", &P::keyframe_interval_s),
      number("keyframes", "min_interval_s", &P::keyframe_min_interval_s),
      integer("keyframes", "min_tracked_features", &P::min_tracked_features),
      number("keyframes", "min_track_fraction", &P::min_track_fraction),
      number("keyframes", "max_parallax_px", &P::max_parallax_px),
      number("keyframes", "max_rotation_rad", &P::max_rotation_rad),
      number("window", "lag_s", &P::lag_s),
      integer("window", "lag_keyframes", &P::lag_keyframes),
      number("smart_factors", "pixel_sigma", &P::pixel_sigma),
      number("smart_factors", "huber_k", &P::huber_k),
      integer("smart_factors", "min_track_observations", &P::min_track_observations),
      number("smart_factors", "outlier_threshold_px", &P::outlier_threshold_px),
      number("smart_factors", "max_landmark_distance_m", &P::max_landmark_distance_m),
      number("smart_factors", "min_disparity_px", &P::min_disparity_px),
      number("smart_factors", "retriangulation_threshold", &P::retriangulation_threshold),
      number("smart_factors", "prediction_gate_px", &P::prediction_gate_px),
      boolean("smart_factors", "landmark_continuity", &P::landmark_continuity),
      number("smoother", "relinearize_rotation", &P::relin_rotation),
      number("smoother", "relinearize_translation", &P::relin_translation),
      number("smoother", "relinearize_velocity", &P::relin_velocity),
      number("smoother", "relinearize_bias", &P::relin_bias),
      integer("smoother", "relinearize_skip", &P::relinearize_skip),
      number("smoother", "wildfire_threshold", &P::wildfire_threshold),
      integer("smoother", "threads", &P::threads),
      number("initialization", "rotation_sigma", &P::init_rotation_sigma),
      number("initialization", "position_sigma", &P::init_position_sigma),
      number("initialization", "velocity_sigma", &P::init_velocity_sigma),
      number("initialization", "accel_bias_sigma", &P::init_accel_bias_sigma),
      number("initialization", "gyro_bias_sigma", &P::init_gyro_bias_sigma),
      number("initialization", "static_duration_s", &P::static_duration_s),
      number("initialization", "static_block_s", &P::static_block_s),
      number("initialization", "static_max_gyro_spread", &P::static_max_gyro_spread),
      number("initialization", "static_max_acc_spread", &P::static_max_acc_spread),
      boolean("zero_motion", "enabled", &P::zero_motion_enabled),
      number("zero_motion", "max_gyro", &P::zero_motion_max_gyro),
      number("zero_motion", "max_acc", &P::zero_motion_max_acc),
      number("zero_motion", "max_pixel_motion", &P::zero_motion_max_pixel_motion),
      number("zero_motion", "velocity_sigma", &P::zero_velocity_sigma),
      number("zero_motion", "rotation_sigma", &P::zero_motion_rotation_sigma),
      number("zero_motion", "translation_sigma", &P::zero_motion_translation_sigma),
      integer("output", "covariance_every_n_keyframes", &P::covariance_every_n_keyframes),
      number("recovery", "rotation_sigma", &P::recovery_rotation_sigma),
      number("recovery", "position_sigma", &P::recovery_position_sigma),
      number("recovery", "velocity_sigma", &P::recovery_velocity_sigma),
      number("recovery", "bias_sigma", &P::recovery_bias_sigma),
      integer("recovery", "max_consecutive_failures", &P::max_consecutive_failures),
      integer("queues", "max_pending_frames", &P::max_pending_frames),
      integer("queues", "max_outputs", &P::max_outputs),
  };
  e.push_back({"imu", "interpolation", [](const YamlDocument& doc, const YamlNode& n, P* p) {
                 Expected<std::string> v = doc.getString(n, "interpolation");
                 if (!v.isOk()) return v.status();
                 if (*v == "zero_order_hold") {
                   p->imu_interpolation = ImuInterpolation::kZeroOrderHold;
                 } else if (*v == "linear") {
                   p->imu_interpolation = ImuInterpolation::kLinear;
                 } else {
                   return doc.error(*n.find("interpolation"),
                                    "must be zero_order_hold or linear, not '" + *v + "'");
                 }
                 return Status::ok();
               }});
  e.push_back(
      {"smart_factors", "linearization", [](const YamlDocument& doc, const YamlNode& n, P* p) {
         Expected<std::string> v = doc.getString(n, "linearization");
         if (!v.isOk()) return v.status();
         if (*v == "hessian") {
           p->smart_linearization = SmartStereoParams::Linearization::kHessian;
         } else if (*v == "jacobian") {
           p->smart_linearization = SmartStereoParams::Linearization::kJacobian;
         } else {
           return doc.error(*n.find("linearization"),
                            "must be hessian or jacobian, not '" + *v + "'");
         }
         return Status::ok();
       }});
  e.push_back(
      {"smoother", "marginal_linearization", [](const YamlDocument& doc, const YamlNode& n, P* p) {
         Expected<std::string> v = doc.getString(n, "marginal_linearization");
         if (!v.isOk()) return v.status();
         if (*v == "free") {
           p->marginal_linearization = MarginalLinearization::kFree;
         } else if (*v == "frozen") {
           p->marginal_linearization = MarginalLinearization::kFrozen;
         } else if (*v == "fej") {
           p->marginal_linearization = MarginalLinearization::kFej;
         } else {
           return doc.error(*n.find("marginal_linearization"),
                            "must be free, frozen or fej, not '" + *v + "'");
         }
         return Status::ok();
       }});
  // The boolean this replaced: true was frozen, false free.
  e.push_back({"smoother", "fix_marginal_linearization",
               [](const YamlDocument& doc, const YamlNode& n, P*) {
                 return doc.error(*n.find("fix_marginal_linearization"),
                                  "is no longer read: use smoother.marginal_linearization: "
                                  "free | frozen | fej (true was frozen, false free)");
               }});
  return e;
}

}  // namespace

Status BackendParams::validate() const {
  CANOPY_RETURN_IF_ERROR(positive("imu.accel_noise_inflation", accel_noise_inflation));
  CANOPY_RETURN_IF_ERROR(positive("imu.gyro_noise_inflation", gyro_noise_inflation));
  CANOPY_RETURN_IF_ERROR(positive("imu.accel_random_walk_inflation", accel_random_walk_inflation));
  CANOPY_RETURN_IF_ERROR(positive("imu.gyro_random_walk_inflation", gyro_random_walk_inflation));
  CANOPY_RETURN_IF_ERROR(positive("imu.max_gap_s", imu_max_gap_s));
  CANOPY_RETURN_IF_ERROR(positive("imu.gap_velocity_sigma", imu_gap_velocity_sigma));
  CANOPY_RETURN_IF_ERROR(positive("imu.gap_rotation_sigma", imu_gap_rotation_sigma));
  CANOPY_RETURN_IF_ERROR(positive("keyframes.interval_s", keyframe_interval_s));
  CANOPY_RETURN_IF_ERROR(nonNegative("keyframes.min_interval_s", keyframe_min_interval_s));
  if (keyframe_min_interval_s > keyframe_interval_s) {
    return invalid("keyframes.min_interval_s", "must not exceed keyframes.interval_s");
  }
  if (min_tracked_features < 0) return invalid("keyframes.min_tracked_features", "must be >= 0");
  if (!(min_track_fraction >= 0.0 && min_track_fraction <= 1.0)) {
    return invalid("keyframes.min_track_fraction", "must be in [0, 1]");
  }
  CANOPY_RETURN_IF_ERROR(nonNegative("keyframes.max_parallax_px", max_parallax_px));
  CANOPY_RETURN_IF_ERROR(nonNegative("keyframes.max_rotation_rad", max_rotation_rad));
  if (lag_keyframes < 0) return invalid("window.lag_keyframes", "must be >= 0");
  if (lag_keyframes == 1) return invalid("window.lag_keyframes", "must be 0 or at least 2");
  if (lag_keyframes == 0) CANOPY_RETURN_IF_ERROR(positive("window.lag_s", lag_s));
  CANOPY_RETURN_IF_ERROR(positive("smart_factors.pixel_sigma", pixel_sigma));
  CANOPY_RETURN_IF_ERROR(nonNegative("smart_factors.huber_k", huber_k));
  if (min_track_observations < 2) {
    return invalid("smart_factors.min_track_observations", "must be at least 2");
  }
  CANOPY_RETURN_IF_ERROR(positive("smart_factors.outlier_threshold_px", outlier_threshold_px));
  CANOPY_RETURN_IF_ERROR(
      positive("smart_factors.max_landmark_distance_m", max_landmark_distance_m));
  CANOPY_RETURN_IF_ERROR(nonNegative("smart_factors.min_disparity_px", min_disparity_px));
  CANOPY_RETURN_IF_ERROR(
      nonNegative("smart_factors.retriangulation_threshold", retriangulation_threshold));
  CANOPY_RETURN_IF_ERROR(positive("smart_factors.prediction_gate_px", prediction_gate_px));
  CANOPY_RETURN_IF_ERROR(positive("smoother.relinearize_rotation", relin_rotation));
  CANOPY_RETURN_IF_ERROR(positive("smoother.relinearize_translation", relin_translation));
  CANOPY_RETURN_IF_ERROR(positive("smoother.relinearize_velocity", relin_velocity));
  CANOPY_RETURN_IF_ERROR(positive("smoother.relinearize_bias", relin_bias));
  if (relinearize_skip < 1) return invalid("smoother.relinearize_skip", "must be >= 1");
  if (threads < 1 || threads > 256) return invalid("smoother.threads", "must be in [1, 256]");
  CANOPY_RETURN_IF_ERROR(nonNegative("smoother.wildfire_threshold", wildfire_threshold));
  CANOPY_RETURN_IF_ERROR(positive("initialization.rotation_sigma", init_rotation_sigma));
  CANOPY_RETURN_IF_ERROR(positive("initialization.position_sigma", init_position_sigma));
  CANOPY_RETURN_IF_ERROR(positive("initialization.velocity_sigma", init_velocity_sigma));
  CANOPY_RETURN_IF_ERROR(positive("initialization.accel_bias_sigma", init_accel_bias_sigma));
  CANOPY_RETURN_IF_ERROR(positive("initialization.gyro_bias_sigma", init_gyro_bias_sigma));
  CANOPY_RETURN_IF_ERROR(positive("initialization.static_duration_s", static_duration_s));
  CANOPY_RETURN_IF_ERROR(positive("initialization.static_block_s", static_block_s));
  CANOPY_RETURN_IF_ERROR(positive("initialization.static_max_gyro_spread", static_max_gyro_spread));
  CANOPY_RETURN_IF_ERROR(positive("initialization.static_max_acc_spread", static_max_acc_spread));
  CANOPY_RETURN_IF_ERROR(positive("zero_motion.max_gyro", zero_motion_max_gyro));
  CANOPY_RETURN_IF_ERROR(positive("zero_motion.max_acc", zero_motion_max_acc));
  CANOPY_RETURN_IF_ERROR(nonNegative("zero_motion.max_pixel_motion", zero_motion_max_pixel_motion));
  CANOPY_RETURN_IF_ERROR(positive("zero_motion.velocity_sigma", zero_velocity_sigma));
  CANOPY_RETURN_IF_ERROR(positive("zero_motion.rotation_sigma", zero_motion_rotation_sigma));
  CANOPY_RETURN_IF_ERROR(positive("zero_motion.translation_sigma", zero_motion_translation_sigma));
  if (covariance_every_n_keyframes < 0) {
    return invalid("output.covariance_every_n_keyframes", "must be >= 0");
  }
  CANOPY_RETURN_IF_ERROR(positive("recovery.rotation_sigma", recovery_rotation_sigma));
  CANOPY_RETURN_IF_ERROR(positive("recovery.position_sigma", recovery_position_sigma));
  CANOPY_RETURN_IF_ERROR(positive("recovery.velocity_sigma", recovery_velocity_sigma));
  CANOPY_RETURN_IF_ERROR(positive("recovery.bias_sigma", recovery_bias_sigma));
  if (max_consecutive_failures < 1) {
    return invalid("recovery.max_consecutive_failures", "must be >= 1");
  }
  if (max_pending_frames < 1) return invalid("queues.max_pending_frames", "must be >= 1");
  if (max_outputs < 1) return invalid("queues.max_outputs", "must be >= 1");
  return Status::ok();
}

ImuParams BackendParams::inflate(const ImuParams& imu) const {
  ImuParams out = imu;
  out.accel_noise_density *= accel_noise_inflation;
  out.gyro_noise_density *= gyro_noise_inflation;
  out.accel_random_walk *= accel_random_walk_inflation;
  out.gyro_random_walk *= gyro_random_walk_inflation;
  return out;
}

SmartStereoParams BackendParams::smartParams() const {
  SmartStereoParams p;
  p.linearization = smart_linearization;
  p.degeneracy = SmartStereoParams::Degeneracy::kZeroFactor;
  p.pixel_sigma = pixel_sigma;
  p.robust = huber_k > 0.0 ? RobustLoss::huber(huber_k) : RobustLoss::none();
  p.triangulation.outlier_threshold = outlier_threshold_px;
  p.triangulation.landmark_distance_threshold = max_landmark_distance_m;
  p.triangulation.min_disparity = min_disparity_px;
  p.triangulation.retriangulation_threshold = retriangulation_threshold;
  // A factor sees at most the window's keyframes (it leaves whole with its oldest pose):
  // lag_keyframes + 1 of them, or one per shortest keyframe interval over lag_s (the early
  // keyframe rules' min_interval_s when it is set; with early rules and no minimum, more can
  // come than interval_s gives: the factor's storage then grows).
  const KeyframeCriteria kc = keyframeCriteria();
  const double shortest =
      kc.early() && keyframe_min_interval_s > 0.0 ? keyframe_min_interval_s : keyframe_interval_s;
  const double per_lag = shortest > 0.0 ? std::ceil(lag_s / shortest) : 0.0;
  p.view_capacity = lag_keyframes > 0 ? lag_keyframes + 1
                                      : static_cast<int>(std::min(per_lag, 1000.0)) + 1;
  return p;
}

std::int64_t BackendParams::smootherLag() const {
  // Key timestamps are keyframe indices with lag_keyframes: keys with index < newest - lag
  // leave, so the window holds lag + 1 keyframes.
  if (lag_keyframes > 0) return lag_keyframes - 1;
  return static_cast<std::int64_t>(std::llround(lag_s * 1e9));
}

Expected<BackendParams> loadBackendParams(const std::string& path) {
  Expected<YamlDocument> loaded = YamlDocument::load(path);
  if (!loaded.isOk()) return loaded.status();
  const YamlDocument& doc = *loaded;
  BackendParams params;
  if (doc.root().kind() == YamlNode::Kind::kNull) return params;  // an empty file
  if (!doc.root().isMap()) return doc.error(doc.root(), "the config must be a map of sections");
  const std::vector<Entry> known = entries();
  for (const auto& [section, node] : doc.root().entries()) {
    bool section_known = false;
    for (const Entry& e : known) section_known = section_known || section == e.section;
    if (!section_known) {
      return doc.error(node,
                       "unknown section (known: imu, keyframes, window, smart_factors, smoother, "
                       "initialization, zero_motion, output, recovery)");
    }
    if (!node.isMap()) return doc.error(node, "must be a map");
    for (const auto& [key, value] : node.entries()) {
      const Entry* entry = nullptr;
      for (const Entry& e : known) {
        if (section == e.section && key == e.key) entry = &e;
      }
      if (entry == nullptr) return doc.error(value, "unknown key");
      CANOPY_RETURN_IF_ERROR(entry->read(doc, node, &params));
    }
  }
  const Status valid = params.validate();
  if (!valid.isOk()) return Status(valid.code(), path + ": " + valid.message());
  return params;
}

}  // namespace canopy::vio
