#include "datasets/simulator/room_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/common/check.h"
#include "datasets/simulator/simulator.h"

// `ivdep` for GCC (see renderRow); other compilers do without it.
#if defined(__GNUC__) && !defined(__clang__)
#define CANOPY_RENDER_IVDEP _Pragma("GCC ivdep")
#else
#define CANOPY_RENDER_IVDEP
#endif

namespace canopy::datasets {
namespace {

// RNG stream of the pixel noise (the simulator's streams are 1..5).
// RNG streams of the pixel noise (the simulator's streams are 1..5): the table of Gaussian
// samples, and the per-row offsets into it.
constexpr std::uint64_t kNoiseTableStream = 101;
constexpr std::uint64_t kNoiseStream = 102;

std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::int64_t floorDiv(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

double smoothstep(double x) { return x * x * (3.0 - 2.0 * x); }
double clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }

// Blur weight of the far cell across the nearest cell edge of a 1D cell grid (cell side s,
// footprint w): `cell` gets the index of the far cell (the near one is cell - 1).
double edgeWeight(double x, double s, double w, std::int64_t* cell) {
  const double e = std::floor(x / s + 0.5);
  *cell = static_cast<std::int64_t>(e);
  return smoothstep(clamp01((x - e * s) / w + 0.5));
}

// The texel layout (one array, so the renderer gathers with indices it computes): first the
// six faces' mean levels (3 x 3 texels each), then level by level the six faces' rasters of
// layer level l (square, n0 · 2^l texels a side plus a padding texel on each side, n0 the
// room's largest extent in coarsest cells). Level index L: 0 the mean, L ≥ 1 layer L - 1.
inline int levelStride(int L, int n0) { return L == 0 ? 3 : (n0 << (L - 1)) + 2; }
inline int levelOffset(int L, int face, int n0) {
  if (L == 0) return 9 * face;
  // Σ_{j<l} (n0 2^j + 2)² = n0² (4^l - 1)/3 + 4 n0 (2^l - 1) + 4 l, with (4^l - 1)/3 the bits
  // 0101...01 (l of them).
  const int l = L - 1;
  const int sum_4 = static_cast<int>(0x55555555u & ((1u << (2 * l)) - 1u));
  const int before = n0 * n0 * sum_4 + 4 * n0 * ((1 << l) - 1) + 4 * l;
  const int stride = levelStride(L, n0);
  return 54 + 6 * before + face * stride * stride;
}

Status invalid(const std::string& message) {
  return Status(StatusCode::kInvalidArgument, "RoomRenderer: " + message);
}

}  // namespace

Status RoomRendererConfig::validate() const {
  if (!(coarsest_cell_m > 0) || !std::isfinite(coarsest_cell_m)) {
    return invalid("coarsest_cell_m must be > 0");
  }
  if (octaves < 1 || octaves > 12) return invalid("octaves must be in [1, 12]");
  if (!(octave_gain > 0) || !std::isfinite(octave_gain)) return invalid("octave_gain must be > 0");
  if (!(contrast >= 0) || !std::isfinite(contrast)) return invalid("contrast must be >= 0");
  if (!(face_brightness_spread >= 0) || face_brightness_spread > 127) {
    return invalid("face_brightness_spread must be in [0, 127]");
  }
  if (!(vignetting >= 0) || vignetting >= 1) return invalid("vignetting must be in [0, 1)");
  if (!(noise_sigma >= 0) || !std::isfinite(noise_sigma)) {
    return invalid("noise_sigma must be >= 0");
  }
  if (max_texels <= 0) return invalid("max_texels must be > 0");
  return Status::ok();
}

RenderCamera renderCameraOf(const SimulatorConfig& config) {
  RenderCamera c;
  c.width = config.width;
  c.height = config.height;
  c.fx = config.fx;
  c.fy = config.fy;
  c.cx = config.cx;
  c.cy = config.cy;
  c.baseline = config.baseline;
  c.T_b_c = config.T_b_c;
  return c;
}

CameraSensorInfo renderedCameraInfo(const SimulatorConfig& config, int camera_index) {
  CameraSensorInfo info;
  info.T_b_c = camera_index == 0
                   ? config.T_b_c
                   : config.T_b_c * Pose3(Rot3(), Eigen::Vector3d(config.baseline, 0.0, 0.0));
  info.rate_hz = config.camera_rate_hz;
  info.width = config.width;
  info.height = config.height;
  info.camera_model = "pinhole";
  info.intrinsics = Eigen::Vector4d(config.fx, config.fy, config.cx, config.cy);
  info.distortion_model = "radial-tangential";
  info.distortion_coefficients = {0.0, 0.0, 0.0, 0.0};
  info.comment = std::string("canopy_simulate --render: ") +
                 (camera_index == 0 ? "left" : "right") +
                 " camera of the rendered rectified stereo pair (no distortion)";
  return info;
}

Expected<RoomRenderer> RoomRenderer::create(const Simulator& sim, const RoomRendererConfig& config,
                                            std::uint64_t seed) {
  return create(sim.roomMin(), sim.roomMax(), renderCameraOf(sim.config()), config, seed);
}

Expected<RoomRenderer> RoomRenderer::create(const Eigen::Vector3d& room_min,
                                            const Eigen::Vector3d& room_max,
                                            const RenderCamera& camera,
                                            const RoomRendererConfig& config, std::uint64_t seed) {
  CANOPY_RETURN_IF_ERROR(config.validate());
  if (!room_min.allFinite() || !room_max.allFinite() || !((room_max - room_min).minCoeff() > 0)) {
    return invalid("the room box is empty or not finite");
  }
  if (camera.width <= 0 || camera.height <= 0) return invalid("camera resolution must be > 0");
  if (!(camera.fx > 0) || !(camera.fy > 0) || !std::isfinite(camera.cx) ||
      !std::isfinite(camera.cy)) {
    return invalid("camera intrinsics must be finite with fx, fy > 0");
  }
  if (!(camera.baseline > 0)) return invalid("camera baseline must be > 0");
  const Eigen::Vector3d size = room_max - room_min;
  RoomRenderer r;
  r.n0_ = std::max(1, static_cast<int>(std::ceil(size.maxCoeff() / config.coarsest_cell_m)));
  {
    // Texels of the layout, which indexes with 32-bit ints.
    double total = 54.0;
    for (int l = 0; l < config.octaves; ++l) {
      const double side = std::ldexp(static_cast<double>(r.n0_), l) + 2.0;
      total += 6.0 * side * side;
    }
    if (total > static_cast<double>(std::min<std::int64_t>(config.max_texels, 1 << 30))) {
      return invalid("the room (" + std::to_string(size.x()) + " x " + std::to_string(size.y()) +
                     " x " + std::to_string(size.z()) + " m) needs " +
                     std::to_string(static_cast<long long>(total)) +
                     " texels at the finest cell size, more than max_texels; use fewer octaves");
    }
  }
  r.room_min_ = room_min;
  r.room_max_ = room_max;
  r.camera_ = camera;
  r.config_ = config;
  r.seed_ = seed;
  r.rng_ = detail::SimRng(seed, kNoiseStream);
  std::vector<Level> levels[6];
  r.buildRasters(levels);
  // All levels in one array, in the layout of levelOffset().
  for (int L = 0; L <= config.octaves; ++L) {
    for (int f = 0; f < 6; ++f) {
      const Level& level = levels[f][static_cast<std::size_t>(L)];
      CANOPY_CHECK(static_cast<std::size_t>(levelOffset(L, f, r.n0_)) == r.texels_.size() &&
                   level.stride == levelStride(L, r.n0_))
          << "texel layout";
      r.texels_.insert(r.texels_.end(), level.data.begin(), level.data.end());
    }
  }
  if (config.noise_sigma > 0.0) {
    detail::SimRng gauss(seed, kNoiseTableStream);
    r.noise_table_.resize(
        std::max<std::size_t>(std::size_t{1} << 18, 8 * static_cast<std::size_t>(camera.width)));
    for (float& n : r.noise_table_) n = static_cast<float>(config.noise_sigma * gauss.gaussian());
  } else {
    r.noise_table_.assign(static_cast<std::size_t>(camera.width) + 1, 0.0f);  // reads zeros
  }

  // Vignetting: 1 - k r², r² split into a column and a row part, r = 1 at the farthest corner.
  const double du = std::max(camera.cx, camera.width - 1 - camera.cx);
  const double dv = std::max(camera.cy, camera.height - 1 - camera.cy);
  const double r2max = std::max(du * du + dv * dv, 1.0);
  r.vignette_u_.resize(static_cast<std::size_t>(camera.width));
  r.vignette_v_.resize(static_cast<std::size_t>(camera.height));
  for (int u = 0; u < camera.width; ++u) {
    r.vignette_u_[static_cast<std::size_t>(u)] =
        static_cast<float>(config.vignetting * (u - camera.cx) * (u - camera.cx) / r2max);
  }
  for (int v = 0; v < camera.height; ++v) {
    r.vignette_v_[static_cast<std::size_t>(v)] =
        static_cast<float>(config.vignetting * (v - camera.cy) * (v - camera.cy) / r2max);
  }
  return r;
}

double RoomRenderer::cellValue(int face, int octave, std::int64_t ix, std::int64_t iy) const {
  std::uint64_t h = mix64(seed_ ^ 0x243F6A8885A308D3ULL);
  h = mix64(h ^ (static_cast<std::uint64_t>(face) << 8 | static_cast<std::uint64_t>(octave)));
  h = mix64(h ^ static_cast<std::uint64_t>(ix));
  h = mix64(h ^ static_cast<std::uint64_t>(iy));
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

void RoomRenderer::buildRasters(std::vector<Level>* levels_of_face) {
  for (int face = 0; face < 6; ++face) {
    // Face means spread evenly over ±spread, in an order fixed by the seed.
    const double u = static_cast<double>(mix64(seed_ ^ (0xB7E151628AED2A6BULL + face)) >> 11) *
                     (1.0 / 9007199254740992.0);
    face_mean_[face] = 128.0 + config_.face_brightness_spread * (2.0 * u - 1.0);

    std::vector<Level>& levels = levels_of_face[face];
    levels.assign(static_cast<std::size_t>(config_.octaves) + 1, Level());
    // levels[0]: the face mean alone (L_{-1}), one texel with its padding, looked up at (0, 0).
    levels[0].na = levels[0].nb = 1;
    levels[0].stride = 3;
    levels[0].data.assign(9, static_cast<float>(face_mean_[face]));
    double amplitude = config_.contrast;
    for (int m = 0; m < config_.octaves; ++m) {
      Level& L = levels[static_cast<std::size_t>(m) + 1];
      // Square, n0 · 2^m ≥ the face's extent in cells of this layer (levelOffset()).
      L.na = L.nb = n0_ << m;
      L.stride = L.na + 2;
      L.data.assign(static_cast<std::size_t>(L.stride) * static_cast<std::size_t>(L.nb + 2), 0.0f);
      const Level& coarser = levels[static_cast<std::size_t>(m)];
      for (int j = -1; j <= L.nb; ++j) {
        for (int i = -1; i <= L.na; ++i) {
          // Texel (i, j) lies in texel (floor(i/2), floor(j/2)) of the coarser level (inside its
          // padded range: floor(-1/2) = -1, floor(na/2) ≤ na of the coarser level); the mean
          // level has the single texel (0, 0).
          const std::int64_t ci = m > 0 ? floorDiv(i, 2) : 0, cj = m > 0 ? floorDiv(j, 2) : 0;
          const double v =
              coarser.data[static_cast<std::size_t>((cj + 1) * coarser.stride + ci + 1)] +
              amplitude * cellValue(face, m, i, j);
          L.data[static_cast<std::size_t>((j + 1) * L.stride + i + 1)] = static_cast<float>(v);
        }
      }
      amplitude *= config_.octave_gain;
    }
  }
}

double RoomRenderer::faceValue(int face, double a, double b, double footprint) const {
  double value = 0.0;
  double amplitude = 1.0;
  for (int o = 0; o < config_.octaves; ++o, amplitude *= config_.octave_gain) {
    const double s = config_.coarsest_cell_m / std::ldexp(1.0, o);
    const double fade = clamp01(s / (2.0 * footprint) - 1.0);
    if (fade <= 0.0) break;  // finer layers are faded out too
    std::int64_t ia = 0, ib = 0;
    const double wa = edgeWeight(a, s, footprint, &ia);
    const double wb = edgeWeight(b, s, footprint, &ib);
    const double v00 = cellValue(face, o, ia - 1, ib - 1), v10 = cellValue(face, o, ia, ib - 1);
    const double v01 = cellValue(face, o, ia - 1, ib), v11 = cellValue(face, o, ia, ib);
    const double near_b = v00 + wa * (v10 - v00);
    const double far_b = v01 + wa * (v11 - v01);
    value += fade * amplitude * (near_b + wb * (far_b - near_b));
  }
  return value;
}

double RoomRenderer::faceIntensity(int face, double a, double b, double footprint) const {
  return face_mean_[face] + config_.contrast * faceValue(face, a, b, footprint);
}

namespace {

// By value (std::min / std::max return references, which keeps GCC from vectorizing).
inline float minf(float a, float b) { return b < a ? b : a; }
inline float maxf(float a, float b) { return a < b ? b : a; }
inline float smoothstepf(float x) { return x * x * (3.0f - 2.0f * x); }
inline float clamp01f(float x) { return minf(1.0f, maxf(0.0f, x)); }

inline float bitsToFloat(std::uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}
inline std::uint32_t floatToBits(float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  return bits;
}

// What one row of one image needs.
struct RowJob {
  int width = 0, octaves = 0;
  float ox = 0, oy = 0, oz = 0;              // camera centre from the room's min corner
  float sx = 0, sy = 0, sz = 0;              // room size
  float rx = 0, ry = 0, rz = 0;              // ray direction of pixel (0, v)
  float step_x = 0, step_y = 0, step_z = 0;  // its change per column
  float q_scale = 0;    // s0 · f: q = s0 / footprint = q_scale · |d_k| / (t |d|)
  float inv_cell0 = 0;  // 1 / s0
  float vignette_row = 0;
  const float* vignette_u = nullptr;
  const float* noise = nullptr;   // width samples
  const float* texels = nullptr;  // in the layout of levelOffset()
  int n0 = 0;
};

// The row buffers (RoomRenderer::Scratch, as plain pointers).
struct RowBuffers {
  std::int32_t *fine_index, *fine_stride, *coarse_index, *coarse_stride;
  float *fine_u, *fine_v, *coarse_u, *coarse_v, *alpha;
};

// Two passes, so that both vectorize: (1) ray, hit face, in-plane point, footprint, levels,
// texel corners and blur offsets, branch-free; (2) texel gathers, blur weights, level blend,
// vignetting, noise and 8 bits.
// On x86-64 it is also compiled for AVX2 and picked at run time (the images are the same:
// the same operations in the same order, no fused multiply-add).
//
// (GCC does not take __restrict on these row buffers as proof that they do not overlap;
// `ivdep` states it: each iteration touches only its own pixel's entries.)
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void renderRow(const RowJob& job, const RowBuffers& b, std::uint8_t* __restrict out) {
  const int W = job.width;
  const int M = job.octaves;
  const float hi_x = job.sx - job.ox, hi_y = job.sy - job.oy, hi_z = job.sz - job.oz;
  const float last_scale = std::ldexp(1.0f, -(M - 1));  // s_{M-1} / s_0

  // (1) The plane of axis k is reached at t_k = A_k / |d_k| (A_k: distance to the plane
  // ahead); the smallest t wins, compared without dividing (A_x |d_y| ≤ A_y |d_x|). Then
  // q = s0 / w = r · 2^e with r in [1, 2): layer m* = e - 1 is the partly faded one, with
  // α = r - 1, and the value is (1 - α) blur(L_{m*-1}) + α blur(L_{m*}) (L_{-1}: the mean;
  // m* ≥ M: every layer full, blur(L_{M-1}); m* < 0: every layer faded, the mean). Level l
  // has cells s0 / 2^l, its cell side over the footprint is q / 2^l (2r for l = m*).
  CANOPY_RENDER_IVDEP
  for (int u = 0; u < W; ++u) {
    const float fu = static_cast<float>(u);
    const float dx = job.rx + fu * job.step_x, dy = job.ry + fu * job.step_y,
                dz = job.rz + fu * job.step_z;
    const float A0 = dx > 0.0f ? hi_x : job.ox, D0 = std::fabs(dx);
    const float A1 = dy > 0.0f ? hi_y : job.oy, D1 = std::fabs(dy);
    const float A2 = dz > 0.0f ? hi_z : job.oz, D2 = std::fabs(dz);
    const int x_before_y = A0 * D1 <= A1 * D0;
    const int x_before_z = A0 * D2 <= A2 * D0;
    const int y_before_z = A1 * D2 <= A2 * D1;
    const int is_x = x_before_y & x_before_z;
    const int is_y = (1 - x_before_y) & y_before_z;
    // In-plane axes (k + 1) % 3 and (k + 2) % 3: x -> (y, z), y -> (z, x), z -> (x, y).
    const float A = is_x ? A0 : (is_y ? A1 : A2);
    const float D = is_x ? D0 : (is_y ? D1 : D2);
    const float da = is_x ? dy : (is_y ? dz : dx);
    const float db = is_x ? dz : (is_y ? dx : dy);
    const float oa = is_x ? job.oy : (is_y ? job.oz : job.ox);
    const float ob = is_x ? job.oz : (is_y ? job.ox : job.oy);
    const float sa = is_x ? job.sy : (is_y ? job.sz : job.sx);
    const float sb = is_x ? job.sz : (is_y ? job.sx : job.sy);
    const float dk = is_x ? dx : (is_y ? dy : dz);
    const int face = 4 - 4 * is_x - 2 * is_y + (dk > 0.0f ? 1 : 0);
    // One division: x = 1 / (A D |d|) gives t = A / D = A² |d| x and q = q_scale D / (t |d|)
    // = q_scale D³ x.
    const float norm = std::sqrt(dx * dx + dy * dy + dz * dz);
    const float x = 1.0f / (A * D * norm);
    const float t = A * A * norm * x;
    const float q = job.q_scale * D * D * D * x;
    const float pa = minf(sa, maxf(0.0f, oa + t * da));
    const float pb = minf(sb, maxf(0.0f, ob + t * db));

    const std::uint32_t bits = floatToBits(q);
    const int mstar = static_cast<int>(bits >> 23) - 128;
    const float r = bitsToFloat((bits & 0x007FFFFFu) | 0x3F800000u);
    const int all_full = mstar >= M;
    // Levels counted from the mean (level 0): layer level l is index l + 1.
    const int fine_level = all_full ? M : (mstar >= 0 ? mstar + 1 : 0);
    const int coarse_level = fine_level > 0 ? fine_level - 1 : 0;
    const float alpha = all_full ? 1.0f : (mstar >= 0 ? r - 1.0f : 1.0f);
    const float fine_ratio = all_full ? q * last_scale : 2.0f * r;
    b.alpha[u] = alpha;
    // 1 / s_l = 2^l / s0 (0 for the mean level, whose one texel is at (0, 0)).
    const float inv_fine =
        fine_level > 0
            ? job.inv_cell0 * bitsToFloat(static_cast<std::uint32_t>(fine_level + 126) << 23)
            : 0.0f;
    const float inv_coarse =
        coarse_level > 0
            ? job.inv_cell0 * bitsToFloat(static_cast<std::uint32_t>(coarse_level + 126) << 23)
            : 0.0f;
    const float uf = pa * inv_fine, vf = pb * inv_fine;
    const float uc = pa * inv_coarse, vc = pb * inv_coarse;
    const int iuf = static_cast<int>(uf + 0.5f), ivf = static_cast<int>(vf + 0.5f);
    const int iuc = static_cast<int>(uc + 0.5f), ivc = static_cast<int>(vc + 0.5f);
    // Cells iu - 1 and iu are at padded indices iu, iu + 1 (the in-plane point lies in
    // [0, size], so iu is in [0, na] of its level); the same along b.
    const int fs = levelStride(fine_level, job.n0), cs = levelStride(coarse_level, job.n0);
    b.fine_stride[u] = fs;
    b.coarse_stride[u] = cs;
    b.fine_index[u] = levelOffset(fine_level, face, job.n0) + ivf * fs + iuf;
    b.coarse_index[u] = levelOffset(coarse_level, face, job.n0) + ivc * cs + iuc;
    b.fine_u[u] = (uf - static_cast<float>(iuf)) * fine_ratio;
    b.fine_v[u] = (vf - static_cast<float>(ivf)) * fine_ratio;
    b.coarse_u[u] = (uc - static_cast<float>(iuc)) * (2.0f * fine_ratio);
    b.coarse_v[u] = (vc - static_cast<float>(ivc)) * (2.0f * fine_ratio);
  }

  // (2) Texel gathers, blur weights, level blend, vignetting, noise and 8 bits.
  CANOPY_RENDER_IVDEP
  for (int u = 0; u < W; ++u) {
    const int fi = b.fine_index[u], fs = b.fine_stride[u];
    const int ci = b.coarse_index[u], cs = b.coarse_stride[u];
    const float f0 = job.texels[fi], f1 = job.texels[fi + 1];
    const float f2 = job.texels[fi + fs], f3 = job.texels[fi + fs + 1];
    const float c0 = job.texels[ci], c1 = job.texels[ci + 1];
    const float c2 = job.texels[ci + cs], c3 = job.texels[ci + cs + 1];
    const float fu = smoothstepf(clamp01f(b.fine_u[u] + 0.5f));
    const float fv = smoothstepf(clamp01f(b.fine_v[u] + 0.5f));
    const float cu = smoothstepf(clamp01f(b.coarse_u[u] + 0.5f));
    const float cv = smoothstepf(clamp01f(b.coarse_v[u] + 0.5f));
    const float fn = f0 + fu * (f1 - f0);
    const float ff = f2 + fu * (f3 - f2);
    const float cn = c0 + cu * (c1 - c0);
    const float cf = c2 + cu * (c3 - c2);
    const float fine = fn + fv * (ff - fn);
    const float coarse = cn + cv * (cf - cn);
    const float value = coarse + b.alpha[u] * (fine - coarse);
    const float g = value * (job.vignette_row - job.vignette_u[u]) + job.noise[u];
    out[u] = static_cast<std::uint8_t>(static_cast<int>(minf(255.0f, maxf(0.0f, g)) + 0.5f));
  }
}

}  // namespace

Status RoomRenderer::renderStereo(const Pose3& T_w_b, GrayImage* left, GrayImage* right) {
  const Pose3 T_w_l = T_w_b * camera_.T_b_c;
  CANOPY_RETURN_IF_ERROR(renderCamera(T_w_l, left));
  return renderCamera(T_w_l * Pose3(Rot3(), Eigen::Vector3d(camera_.baseline, 0.0, 0.0)), right);
}

Status RoomRenderer::renderCamera(const Pose3& T_w_c, GrayImage* image) {
  const Eigen::Vector3d o = T_w_c.translation() - room_min_;
  const Eigen::Vector3d size = room_max_ - room_min_;
  if (!((o.array() > 0.0).all() && (o.array() < size.array()).all())) {
    return invalid("camera centre (" + std::to_string(T_w_c.translation().x()) + ", " +
                   std::to_string(T_w_c.translation().y()) + ", " +
                   std::to_string(T_w_c.translation().z()) + ") is not inside the room");
  }
  const int W = camera_.width, H = camera_.height;
  const std::size_t w = static_cast<std::size_t>(W);
  image->width = W;
  image->height = H;
  image->pixels.resize(w * static_cast<std::size_t>(H));
  Scratch& s = scratch_;
  s.resize(w);
  const RowBuffers buffers{s.fine_index.data(),    s.fine_stride.data(), s.coarse_index.data(),
                           s.coarse_stride.data(), s.fine_u.data(),      s.fine_v.data(),
                           s.coarse_u.data(),      s.coarse_v.data(),    s.alpha.data()};

  const int M = config_.octaves;
  const Eigen::Matrix3d& R = T_w_c.rotation().matrix();
  RowJob job;
  job.width = W;
  job.octaves = M;
  job.ox = static_cast<float>(o.x());
  job.oy = static_cast<float>(o.y());
  job.oz = static_cast<float>(o.z());
  job.sx = static_cast<float>(size.x());
  job.sy = static_cast<float>(size.y());
  job.sz = static_cast<float>(size.z());
  job.step_x = static_cast<float>(R(0, 0) / camera_.fx);
  job.step_y = static_cast<float>(R(1, 0) / camera_.fx);
  job.step_z = static_cast<float>(R(2, 0) / camera_.fx);
  job.q_scale = static_cast<float>(config_.coarsest_cell_m * std::min(camera_.fx, camera_.fy));
  job.inv_cell0 = static_cast<float>(1.0 / config_.coarsest_cell_m);
  job.vignette_u = vignette_u_.data();
  job.texels = texels_.data();
  job.n0 = n0_;
  const bool noisy = config_.noise_sigma > 0.0;
  const std::size_t noise_range = noise_table_.size() - w;
  for (int v = 0; v < H; ++v) {
    const Eigen::Vector3d row0 =
        R * Eigen::Vector3d(-camera_.cx / camera_.fx, (v - camera_.cy) / camera_.fy, 1.0);
    job.rx = static_cast<float>(row0.x());
    job.ry = static_cast<float>(row0.y());
    job.rz = static_cast<float>(row0.z());
    job.vignette_row = 1.0f - vignette_v_[static_cast<std::size_t>(v)];
    job.noise = noise_table_.data() + (noisy ? rng_.below(noise_range) : 0);
    renderRow(job, buffers, image->pixels.data() + static_cast<std::size_t>(v) * w);
  }
  return Status::ok();
}

void RoomRenderer::Scratch::resize(std::size_t w) {
  if (alpha.size() == w) return;
  for (std::vector<float>* v : {&fine_u, &fine_v, &coarse_u, &coarse_v, &alpha}) v->assign(w, 0.0f);
  for (std::vector<std::int32_t>* v : {&fine_index, &fine_stride, &coarse_index, &coarse_stride}) {
    v->assign(w, 0);
  }
}

}  // namespace canopy::datasets
