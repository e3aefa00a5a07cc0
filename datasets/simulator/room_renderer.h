// RoomRenderer: 8-bit grayscale images of the simulator's room (the axis-aligned box whose six
// faces carry the landmarks, Simulator::roomMin()/roomMax()) as seen by its rectified pinhole
// stereo pair, so the image front end can be tested on long sequences with exact ground truth.
// No OpenCV: the datasets library builds without it.
//
// Geometry. Pixel (u, v) (integer coordinates are pixel centres, as in the simulator's
// projection and the front end) is the ray d_c = ((u - cx)/fx, (v - cy)/fy, 1) of the camera;
// in the world it starts at the camera centre, which must lie strictly inside the box, and hits
// the face whose plane it reaches first, at depth t (d_c has unit z, so t is the depth).
// Faces are numbered 2·axis + side (axis 0, 1, 2 = x, y, z; side 0 at roomMin, 1 at roomMax);
// the in-plane coordinates of a point p on face (axis, side) are
//   a = p[(axis + 1) % 3] - roomMin[(axis + 1) % 3],  b = p[(axis + 2) % 3] - roomMin[...].
// The left camera is T_w_b · T_b_c; the right one is shifted by +baseline along its x axis.
//
// Texture. Each face carries a sum of `octaves` layers of blocky value noise: layer o has
// square cells of side s_o = coarsest_cell_m / 2^o, each with a grey value uniform in [-1, 1]
// from a hash of (seed, face, o, cell ix, iy), weighted by octave_gain^o. Every layer has
// corners at its own scale, and nothing repeats (KLT is not fooled by periodic texture).
//
// Anti-aliasing (analytic, one sample per pixel). The pixel footprint on the surface is
//   w = t / (f · cos i),  f = min(fx, fy), cos i = |d_axis| / |d|
// (the depth over the focal length is the footprint across the ray; 1/cos i stretches it on an
// oblique face). Layer o is faded by clamp(s_o / (2w) - 1, 0, 1) (full when its cells are at
// least 4 footprints, gone below 2), and each of its cell edges is blurred over one footprint:
// across an edge at position e the weight of the far cell is S(clamp((x - e)/w + 1/2, 0, 1)),
// S the smoothstep 3x² - 2x³ (only the nearest edge matters: a kept layer's edges are ≥ 2w
// apart). faceValue() evaluates this definition layer by layer. The renderer gets the same
// value faster: the layers are nested (every edge of layer o is an edge of layer o + 1), so
// the sum of the blurred layers 0..m equals the same blur applied to the sum raster
// L_m = layer 0 + ... + layer m at the cell size of layer m, and since only the finest kept
// layer m* is partly faded, the value is (1 - α)·blur(L_{m*-1}) + α·blur(L_{m*}), α its fade:
// two lookups of four texels, as in trilinear mip-mapping.
//
// Grey level = face_mean + contrast · value (face_mean = 128 ± face_brightness_spread, per
// face), times the vignetting factor 1 - vignetting · r² (r = 1 at the image corner), plus
// pixel noise, rounded and clamped to [0, 255]. The noise of a row is a run of a table of
// 2^18 Gaussian samples (noise_sigma, from detail::SimRng) starting at an offset drawn per row
// and image: a Gaussian draw per pixel would cost as much as the rendering, and two rows share
// noise only when their random runs overlap, at an unrelated position. A renderer made with
// the same seed gives the same images bit for bit on a platform (compilers that fuse
// multiply-adds, e.g. on aarch64, may change a grey level here and there).
//
// Speed: float arithmetic, the ray direction of each pixel as row start + u · column step, one
// division and one square root per pixel, each row in two passes that vectorize (geometry and
// level selection; then texel gathers, blend and shading), on x86-64 also compiled for AVX2
// and picked at run time; nothing is allocated after the first image into a buffer (the caller
// owns the images; the row buffers are members).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/common/expected.h"
#include "core/manifold/pose3.h"
#include "datasets/euroc/euroc_types.h"
#include "datasets/simulator/rng.h"
#include "datasets/simulator/simulator_config.h"

namespace canopy::datasets {

class Simulator;

// Row-major 8-bit grayscale image.
struct GrayImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;
  std::uint8_t at(int x, int y) const {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
};

struct RoomRendererConfig {
  double coarsest_cell_m = 0.8;          // cell side of layer 0
  int octaves = 6;                       // layers: 0.8, 0.4, 0.2, 0.1, 0.05, 0.025 m by default
  double octave_gain = 0.85;             // amplitude ratio of one layer to the next coarser one
  double contrast = 30.0;                // grey levels per unit of texture value
  double face_brightness_spread = 20.0;  // grey levels: face means are 128 ± this
  double vignetting = 0.1;               // relative darkening at the image corner
  double noise_sigma = 1.5;              // grey levels; 0: no noise
  // Refuses rasters larger than this many texels in all (a huge room at fine cells).
  std::int64_t max_texels = 64 << 20;

  // kInvalidArgument naming the field.
  Status validate() const;
};

// The rectified stereo pair being rendered.
struct RenderCamera {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double baseline = 0;  // right camera at +baseline along the left camera's x axis
  Pose3 T_b_c;          // body <- left camera
};

// The simulator's camera.
RenderCamera renderCameraOf(const SimulatorConfig& config);

// The EuRoC cam0 (camera_index 0) / cam1 sensor.yaml contents of the rendered pair: pinhole,
// radial-tangential with zero coefficients, T_BS = T_b_c for cam0 and T_b_c · (I, (b, 0, 0))
// for cam1, the simulator's resolution and rate.
CameraSensorInfo renderedCameraInfo(const SimulatorConfig& config, int camera_index);

class RoomRenderer {
 public:
  // kInvalidArgument for an invalid config or camera, or an empty box.
  static Expected<RoomRenderer> create(const Eigen::Vector3d& room_min,
                                       const Eigen::Vector3d& room_max, const RenderCamera& camera,
                                       const RoomRendererConfig& config, std::uint64_t seed);
  // The room and camera of `sim`.
  static Expected<RoomRenderer> create(const Simulator& sim, const RoomRendererConfig& config,
                                       std::uint64_t seed);

  // Both images at body pose T_w_b (each resized on first use only). kInvalidArgument when a
  // camera centre is not strictly inside the room.
  Status renderStereo(const Pose3& T_w_b, GrayImage* left, GrayImage* right);
  // One image of a camera at pose T_w_c (world <- camera).
  Status renderCamera(const Pose3& T_w_c, GrayImage* image);

  // The texture value (before face mean, contrast, vignetting and noise) of face `face` at
  // in-plane coordinates (a, b) [m] for footprint w [m], by the layer-by-layer definition.
  double faceValue(int face, double a, double b, double footprint) const;
  // face_mean + contrast · faceValue: the grey level without vignetting and noise.
  double faceIntensity(int face, double a, double b, double footprint) const;

  const RenderCamera& camera() const { return camera_; }
  const RoomRendererConfig& config() const { return config_; }
  const Eigen::Vector3d& roomMin() const { return room_min_; }
  const Eigen::Vector3d& roomMax() const { return room_max_; }
  // The mean grey level of a face.
  double faceMean(int face) const { return face_mean_[static_cast<std::size_t>(face)]; }

 private:
  // One level of the sum rasters of a face while building: L_m at cell size s_m, with one
  // texel of padding on each side (texel (i, j) of the face at data[(j + 1) · stride + i + 1]).
  struct Level {
    int na = 0, nb = 0;  // texels along a and b (without the padding)
    int stride = 0;
    std::vector<float> data;
  };

  RoomRenderer() : rng_(0, 0) {}
  double cellValue(int face, int octave, std::int64_t ix, std::int64_t iy) const;
  // Per face: the mean (L_{-1}), then L_0 .. L_{octaves-1}, each including the mean; also
  // sets face_mean_.
  void buildRasters(std::vector<Level>* levels_of_face);

  Eigen::Vector3d room_min_, room_max_;
  RenderCamera camera_;
  RoomRendererConfig config_;
  std::uint64_t seed_ = 0;
  detail::SimRng rng_;
  double face_mean_[6] = {};
  std::vector<float> noise_table_;
  // Per-row work buffers of renderCamera(): per pixel the index of the texel corner and the row
  // stride of the fine and the coarse level, their blur offsets, and the blend weight.
  struct Scratch {
    std::vector<std::int32_t> fine_index, fine_stride, coarse_index, coarse_stride;
    std::vector<float> fine_u, fine_v, coarse_u, coarse_v, alpha;
    void resize(std::size_t w);
  };
  Scratch scratch_;
  // The rasters of every level of every face (layout in the .cc: levelOffset()); n0_ is the
  // room's largest extent in coarsest cells.
  std::vector<float> texels_;
  int n0_ = 1;
  std::vector<float> vignette_u_, vignette_v_;  // per column and row: the r² parts
};

}  // namespace canopy::datasets
