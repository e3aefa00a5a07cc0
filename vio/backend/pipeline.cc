#include "vio/backend/pipeline.h"

#include <optional>
#include <string>
#include <utility>

namespace canopy::vio {
namespace {

std::string ns(std::int64_t t) { return std::to_string(t) + " ns"; }

}  // namespace

Status PipelineParams::validate() const {
  if (imu_queue_capacity == 0) {
    return Status(StatusCode::kInvalidArgument, "PipelineParams: imu_queue_capacity is 0");
  }
  if (frame_queue_capacity == 0) {
    return Status(StatusCode::kInvalidArgument, "PipelineParams: frame_queue_capacity is 0");
  }
  return Status::ok();
}

Expected<std::unique_ptr<Pipeline>> Pipeline::create(std::unique_ptr<Backend> backend,
                                                     const PipelineParams& params) {
  if (backend == nullptr) {
    return Status(StatusCode::kInvalidArgument, "Pipeline::create: no backend");
  }
  CANOPY_RETURN_IF_ERROR(params.validate());
  return std::unique_ptr<Pipeline>(new Pipeline(std::move(backend), params));
}

Pipeline::Pipeline(std::unique_ptr<Backend> backend, const PipelineParams& params)
    : params_(params), backend_(std::move(backend)), published_(backend_->imuRate()) {
  imu_ = RingQueue<ImuSample>(params_.imu_queue_capacity);
  frames_ = RingQueue<StereoFrame>(params_.frame_queue_capacity);
  frames_.forEachSlot(
      [&](StereoFrame& f) { f.observations.reserve(params_.observations_per_frame); });
  outputs_ = RingQueue<KeyframeOutput>(params_.output_queue_capacity);
  worker_ = std::thread(&Pipeline::run, this);
}

Pipeline::~Pipeline() { stop(); }

Status Pipeline::addImu(const ImuSample& sample) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    CANOPY_RETURN_IF_ERROR(queueImu(sample));
  }
  work_cv_.notify_one();  // after unlocking: the worker wakes to a free mutex
  return Status::ok();
}

Status Pipeline::queueImu(const ImuSample& sample) {
  if (stop_) {
    return Status(StatusCode::kFailedPrecondition,
                  "Pipeline::addImu: stopped (sample at " + ns(sample.t_ns) + ")");
  }
  if (has_imu_ && sample.t_ns <= last_imu_t_) {
    return Status(sample.t_ns == last_imu_t_ ? StatusCode::kAlreadyExists
                                             : StatusCode::kInvalidArgument,
                  "Pipeline::addImu: IMU sample at " + ns(sample.t_ns) +
                      " is not after the last queued one, " + ns(last_imu_t_));
  }
  if (imu_.full()) {
    ++stats_.imu_refused_full;
    return Status(StatusCode::kFailedPrecondition,
                  "Pipeline::addImu: IMU queue full (" + std::to_string(imu_.capacity()) +
                      " samples), sample at " + ns(sample.t_ns) + " refused");
  }
  imu_.pushSlot() = sample;
  has_imu_ = true;
  last_imu_t_ = sample.t_ns;
  ++stats_.imu_accepted;
  if (imu_.size() > stats_.max_imu_queued) stats_.max_imu_queued = imu_.size();
  return Status::ok();
}

void Pipeline::handOver(std::int64_t t_ns) {
  const KeyframeCriteria c = backend_->params().keyframeCriteria();
  if (!has_keyframe_ref_) {
    has_keyframe_ref_ = true;  // the first frame starts the window
    keyframe_ref_t_ = t_ns;
  } else if (t_ns - keyframe_ref_t_ < c.earliestNs()) {
    // certainly not a keyframe
  } else if (!keyframe_ref_uncertain_ && t_ns - keyframe_ref_t_ >= c.intervalNs()) {
    keyframe_ref_t_ = t_ns;  // certainly a keyframe
  } else {
    keyframe_ref_uncertain_ = true;
  }
}

std::size_t Pipeline::frameToDrop() {
  if (params_.frame_overload == FrameOverload::kDropNonKeyframesFirst) {
    // From the newest keyframe (keyframe_ref_t_), through the pending frames in order: a frame
    // before the earliest next keyframe time is certainly not a keyframe; one at or after
    // interval_s certainly is (the time rule, when every frame before it was certainly not),
    // and the next ones are then measured from it; between the two it depends on its tracks
    // (KeyframePolicy), and nothing after it is certain.
    const KeyframeCriteria c = backend_->params().keyframeCriteria();
    bool has_ref = has_keyframe_ref_;
    std::int64_t ref = keyframe_ref_t_;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const std::int64_t t = frames_.at(i).t_ns;
      if (has_ref && t - ref < c.earliestNs()) {
        ++stats_.frames_dropped_non_keyframe;
        return i;
      }
      if (keyframe_ref_uncertain_ || (has_ref && t - ref < c.intervalNs())) break;
      has_ref = true;
      ref = t;
    }
  }
  ++stats_.frames_dropped_oldest;
  return 0;
}

Status Pipeline::addFrame(const StereoFrame& frame) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    CANOPY_RETURN_IF_ERROR(queueFrame(frame));
  }
  work_cv_.notify_one();
  return Status::ok();
}

Status Pipeline::queueFrame(const StereoFrame& frame) {
  if (stop_) {
    return Status(StatusCode::kFailedPrecondition,
                  "Pipeline::addFrame: stopped (frame at " + ns(frame.t_ns) + ")");
  }
  if (has_frame_ && frame.t_ns <= last_frame_t_) {
    return Status(frame.t_ns == last_frame_t_ ? StatusCode::kAlreadyExists
                                              : StatusCode::kInvalidArgument,
                  "Pipeline::addFrame: frame at " + ns(frame.t_ns) +
                      " is not after the last queued one, " + ns(last_frame_t_));
  }
  if (frames_.full()) frames_.erase(frameToDrop());
  StereoFrame& slot = frames_.pushSlot();
  slot.t_ns = frame.t_ns;
  slot.observations.assign(frame.observations.begin(), frame.observations.end());
  has_frame_ = true;
  last_frame_t_ = frame.t_ns;
  ++stats_.frames_accepted;
  if (frames_.size() > stats_.max_frames_queued) stats_.max_frames_queued = frames_.size();
  return Status::ok();
}

bool Pipeline::popOutput(KeyframeOutput* out) {
  std::lock_guard<std::mutex> lock(output_mutex_);
  if (outputs_.empty()) return false;
  *out = std::move(outputs_.at(0));
  outputs_.popFront();
  return true;
}

Expected<ImuRateState> Pipeline::predict(std::int64_t t_ns) const {
  std::unique_lock<std::mutex> lock(rate_mutex_);
  const ImuRatePropagator state = published_;
  lock.unlock();
  return state.predict(t_ns);
}

void Pipeline::publishImuRate() {
  std::lock_guard<std::mutex> lock(rate_mutex_);
  published_ = backend_->imuRate();
}

void Pipeline::deliverOutputs() {
  KeyframeOutput out;
  while (backend_->popOutput(&out)) {
    if (params_.on_output) params_.on_output(out);
    std::uint64_t dropped = 0;
    if (outputs_.capacity() > 0) {
      std::lock_guard<std::mutex> lock(output_mutex_);
      if (outputs_.full()) {
        outputs_.popFront();
        dropped = 1;
      }
      outputs_.pushSlot() = std::move(out);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.outputs;
    stats_.outputs_dropped += dropped;
  }
}

void Pipeline::run() {
  // The worker's copy of the frame being processed: swapped with the queue's slot, so both
  // keep their reserved capacity.
  StereoFrame frame;
  frame.observations.reserve(params_.observations_per_frame);
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    work_cv_.wait(lock, [&] { return stop_ || !imu_.empty() || !frames_.empty() || finish_; });
    if (stop_) break;
    busy_ = true;
    const bool imu_first =
        !imu_.empty() && (frames_.empty() || imu_.at(0).t_ns <= frames_.at(0).t_ns);
    Status st;
    std::optional<std::optional<std::int64_t>> backend_keyframe;  // set: the Backend's newest
    enum { kImu, kFrame, kFinish } kind;
    if (imu_first) {
      kind = kImu;
      const ImuSample sample = imu_.at(0);
      imu_.popFront();
      lock.unlock();
      st = backend_->addImu(sample);
    } else if (!frames_.empty()) {
      kind = kFrame;
      frames_.popFront(&frame);
      handOver(frame.t_ns);
      lock.unlock();
      st = backend_->addFrame(frame);
      // When the Backend has decided on every frame it was given, its newest keyframe is the
      // reference (read here: the Backend is the worker's alone).
      if (backend_->pendingFrames() == 0) backend_keyframe = backend_->lastKeyframeTime();
    } else {
      kind = kFinish;
      lock.unlock();
      backend_->finish();
    }
    deliverOutputs();
    publishImuRate();
    lock.lock();
    busy_ = false;
    if (kind == kImu) {
      ++stats_.imu_processed;
      if (!st.isOk()) ++stats_.imu_rejected;
    } else if (kind == kFrame) {
      ++stats_.frames_processed;
      if (backend_keyframe) {
        has_keyframe_ref_ = backend_keyframe->has_value();
        keyframe_ref_t_ = backend_keyframe->value_or(0);
        keyframe_ref_uncertain_ = false;
      }
      if (!st.isOk()) ++stats_.frames_rejected;
    } else {
      finish_ = false;
    }
    if (!st.isOk()) last_error_ = st;
    if (idle()) idle_cv_.notify_all();
  }
  stats_.discarded_at_stop = imu_.size() + frames_.size();
  imu_.clear();
  frames_.clear();
  idle_cv_.notify_all();
}

Status Pipeline::flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  idle_cv_.wait(lock, [&] { return stop_ || idle(); });
  if (stop_) return Status(StatusCode::kFailedPrecondition, "Pipeline::flush: stopped");
  return Status::ok();
}

Status Pipeline::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_) return Status(StatusCode::kFailedPrecondition, "Pipeline::finish: stopped");
    finish_ = true;
    work_cv_.notify_one();
  }
  return flush();
}

void Pipeline::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    work_cv_.notify_one();
  }
  if (worker_.joinable()) worker_.join();
}

PipelineStats Pipeline::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

Status Pipeline::lastBackendError() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_error_;
}

}  // namespace canopy::vio
