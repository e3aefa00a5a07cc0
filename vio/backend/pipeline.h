// Pipeline: the back end on its own thread (issue 17, section 1), for a front end whose IMU
// and camera callbacks must not wait for a keyframe update (8-22 ms at p99).
//
//   auto backend = Backend::create(params, imu, camera).value();
//   backend->initialize(t0_ns, state, bias);            // before handing it over
//   auto pipeline = Pipeline::create(std::move(backend), PipelineParams()).value();
//   IMU callback:    pipeline->addImu(sample);           // copies, returns at once
//   camera callback: pipeline->addFrame(frame);          // copies, returns at once
//   anywhere:        pipeline->predict(t_ns);            // the IMU-rate state
//   consumer:        while (pipeline->popOutput(&out)) ...   (or PipelineParams::on_output)
//   end of a replay: pipeline->finish();  pipeline->stop();
//
// addImu() and addFrame() copy into bounded ring buffers allocated at create() (a frame's
// observations into a slot's reserved vector: no allocation per call while a frame has at
// most observations_per_frame of them). The worker thread drains both queues into the
// Backend in timestamp order: the IMU samples at or before the oldest pending frame's time,
// then the frame.
//
// Overload. IMU samples are never dropped: the IMU queue holds imu_queue_capacity samples
// (sizeof(ImuSample) = 56 bytes; the default 4096 is 229 kB, 20 s at 200 Hz) and a sample
// that does not fit is refused with kFailedPrecondition ("IMU queue full") and counted: the
// queue does not grow. When the frame queue is full, a frame is dropped to make room
// (FrameOverload): by default the oldest pending frame that is certainly not a keyframe,
// else the oldest pending frame. A frame's keyframe status is only known when the Backend
// looks at its tracks (KeyframePolicy), so the pipeline uses the time rules as bounds, from
// the newest frame known to be a keyframe (the Backend's newest, or a frame handed to it
// since that the time rule makes one): a frame less than KeyframeCriteria::earliestNs()
// after it (keyframes.interval_s with only the time rule on, else keyframes.min_interval_s)
// cannot be a keyframe; one at least interval_s after it is one, and the frames after are
// measured from that frame; a frame in between ends the search (what follows it depends on
// its tracks). With only the time rule on (the default) this is exact, but for a window
// restart (Backend re-initialization: any frame is then a keyframe). Drops are counted in
// PipelineStats.
//
// Threads. Every public member may be called from any thread, concurrently, except:
//   - addImu() calls must come in time order, and so must addFrame() calls (each from one
//     producer thread at a time, or serialized by the caller);
//   - the on_output callback runs on the worker thread, outside the Pipeline's locks; it may
//     call popOutput(), predict(), stats(), but not flush(), finish() or stop() (they would
//     wait for the worker, which is running the callback);
//   - backend() only after stop().
// predict() takes a short lock (a copy of the published IMU-rate state, ~3 kB) and
// propagates outside it; it never waits for the keyframe update.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/common/expected.h"
#include "core/common/status.h"
#include "vio/backend/backend.h"
#include "vio/backend/imu_rate.h"
#include "vio/backend/ring_queue.h"

namespace canopy::vio {

enum class FrameOverload {
  kDropNonKeyframesFirst,  // the oldest pending frame that cannot be a keyframe, else the oldest
  kDropOldest,             // the oldest pending frame
};

struct PipelineParams {
  std::size_t imu_queue_capacity = 4096;     // samples (56 bytes each), see the header
  std::size_t frame_queue_capacity = 4;      // frames pending (0.2 s at 20 Hz)
  std::size_t observations_per_frame = 512;  // reserved per frame slot (32 bytes each)
  std::size_t output_queue_capacity = 64;    // for popOutput(); 0: only the callback
  FrameOverload frame_overload = FrameOverload::kDropNonKeyframesFirst;
  // Called on the worker thread for every keyframe output (see the header's threading rules).
  std::function<void(const KeyframeOutput&)> on_output;

  // kInvalidArgument naming the field for a zero IMU or frame capacity.
  Status validate() const;
};

struct PipelineStats {
  std::uint64_t imu_accepted = 0, frames_accepted = 0;  // queued
  std::uint64_t imu_processed = 0, frames_processed = 0;  // handed to the Backend
  std::uint64_t imu_refused_full = 0;  // the IMU queue was full (never dropped)
  std::uint64_t frames_dropped_non_keyframe = 0, frames_dropped_oldest = 0;
  // The Backend refused it (lastBackendError() has the newest such status).
  std::uint64_t imu_rejected = 0, frames_rejected = 0;
  std::uint64_t outputs = 0, outputs_dropped = 0;  // the poll queue was full: oldest dropped
  std::uint64_t discarded_at_stop = 0;             // still queued when stop() came
  std::size_t max_imu_queued = 0, max_frames_queued = 0;  // high-water marks
};

class Pipeline {
 public:
  // Starts the worker. `backend` may be initialized already (Backend::initialize or
  // initializeStatic); kInvalidArgument for a null backend or invalid params.
  static Expected<std::unique_ptr<Pipeline>> create(std::unique_ptr<Backend> backend,
                                                    const PipelineParams& params);
  ~Pipeline();  // stop()
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Queue the input and return. kFailedPrecondition after stop() or when the IMU queue is
  // full; kInvalidArgument / kAlreadyExists for a timestamp older than / equal to the last
  // queued one of its stream (the queues must stay in time order). The Backend's own checks
  // run on the worker: their refusals are counted (stats()) and kept (lastBackendError()).
  Status addImu(const ImuSample& sample);
  Status addFrame(const StereoFrame& frame);

  // Outputs, oldest first (when output_queue_capacity > 0).
  bool popOutput(KeyframeOutput* out);
  // Backend::predict on the state the worker published after its newest IMU sample.
  Expected<ImuRateState> predict(std::int64_t t_ns) const;

  // Blocks until everything queued has been given to the Backend and processed.
  // kFailedPrecondition when the worker was stopped before.
  Status flush();
  // End of the streams: flush(), then Backend::finish() on the worker (the frames still
  // waiting for IMU), and waits for it.
  Status finish();
  // The worker ends after the input it is processing; what is still queued is discarded
  // (counted). Idempotent; later add*() calls are refused.
  void stop();

  PipelineStats stats() const;
  Status lastBackendError() const;
  // The Backend (faults, smoother), only after stop().
  const Backend& backend() const { return *backend_; }

 private:
  Pipeline(std::unique_ptr<Backend> backend, const PipelineParams& params);
  void run();  // the worker
  // add*() under the mutex: the checks and the copy into the queue.
  Status queueImu(const ImuSample& sample);
  Status queueFrame(const StereoFrame& frame);
  // The pending frame to drop for the new one (FrameOverload); counts it.
  std::size_t frameToDrop();
  // Under the mutex, as the frame at t_ns goes to the Backend: the keyframe reference.
  void handOver(std::int64_t t_ns);
  // After a Backend call on the worker: its outputs to the queue and callback, the
  // published IMU-rate state.
  void deliverOutputs();
  void publishImuRate();
  bool idle() const { return imu_.empty() && frames_.empty() && !busy_ && !finish_; }

  PipelineParams params_;
  std::unique_ptr<Backend> backend_;

  mutable std::mutex mutex_;            // queues, flags, stats
  std::condition_variable work_cv_;     // the worker waits for input
  std::condition_variable idle_cv_;     // flush() waits for the worker
  // Bounded ring buffers of pre-allocated slots (full() is checked before each push),
  // guarded by the Pipeline's mutex.
  RingQueue<ImuSample> imu_;
  RingQueue<StereoFrame> frames_;
  bool has_imu_ = false, has_frame_ = false;  // the last queued times below are set
  std::int64_t last_imu_t_ = 0, last_frame_t_ = 0;
  // The newest frame known to be a keyframe (see the header): the Backend's newest keyframe
  // when it has decided on every frame handed to it, else the newest handed frame that the
  // time rules make one. Uncertain: a frame handed since may be a keyframe (its tracks
  // decide), so no later frame is certainly one.
  bool has_keyframe_ref_ = false;
  std::int64_t keyframe_ref_t_ = 0;
  bool keyframe_ref_uncertain_ = false;
  bool busy_ = false;    // the worker is in a Backend call
  bool finish_ = false;  // finish() requested
  bool stop_ = false;
  PipelineStats stats_;
  Status last_error_;

  mutable std::mutex output_mutex_;
  RingQueue<KeyframeOutput> outputs_;

  mutable std::mutex rate_mutex_;
  ImuRatePropagator published_;  // the IMU-rate state after the worker's newest sample

  std::thread worker_;  // last: started when everything above is constructed
};

}  // namespace canopy::vio
