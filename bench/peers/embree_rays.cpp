// Native Embree 3 (C API) traversal of the rays prism's `trace` benchmark writes, so both
// trace the very same rays: `prism bench trace --dump-rays DIR` writes NAME_camera.rays,
// NAME_shadow.rays and NAME_bounce.rays (records of 8 little-endian f32: origin, t_min,
// direction, t_max). Built and run by embree_rays.py; see the README there.
//
// usage: embree_rays MESH.obj DIR NAME [--reps N] [--threads T]
// stdout: one JSON object per line: build, then one per ray set and method.

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

static double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Positions and triangle indices of an OBJ file ("v x y z" and "f a b c ..." lines, polygons
// fanned; texture and normal indices ignored). Enough for the benchmark meshes.
struct Mesh {
  std::vector<float> vertices;  // xyz per vertex, plus one float of padding (Embree reads 16 B)
  std::vector<uint32_t> indices;
};

static bool load_obj(const char* path, Mesh& m) {
  FILE* f = fopen(path, "r");
  if (!f) return false;
  char line[4096];
  std::vector<long> poly;
  while (fgets(line, sizeof line, f)) {
    if (line[0] == 'v' && line[1] == ' ') {
      float x, y, z;
      if (sscanf(line + 2, "%f %f %f", &x, &y, &z) != 3) { fclose(f); return false; }
      m.vertices.insert(m.vertices.end(), {x, y, z});
    } else if (line[0] == 'f' && line[1] == ' ') {
      poly.clear();
      char* p = line + 2;
      for (;;) {
        char* end;
        long i = strtol(p, &end, 10);
        if (end == p) break;
        long n = (long)(m.vertices.size() / 3);
        poly.push_back(i < 0 ? n + i : i - 1);
        p = end;
        while (*p && *p != ' ' && *p != '\t' && *p != '\n') p++;  // skip /vt/vn
      }
      for (size_t k = 1; k + 1 < poly.size(); k++)
        m.indices.insert(m.indices.end(), {(uint32_t)poly[0], (uint32_t)poly[k], (uint32_t)poly[k + 1]});
    }
  }
  fclose(f);
  size_t nv = m.vertices.size() / 3;
  for (uint32_t i : m.indices)
    if (i >= nv) return false;
  m.vertices.push_back(0.f);
  return !m.indices.empty();
}

struct Ray {
  float origin[3], t_min, direction[3], t_max;
};

static std::vector<Ray> load_rays(const std::string& path) {
  std::vector<Ray> rays;
  FILE* f = fopen(path.c_str(), "rb");
  if (!f) { fprintf(stderr, "cannot open %s\n", path.c_str()); exit(2); }
  fseek(f, 0, SEEK_END);
  long bytes = ftell(f);
  fseek(f, 0, SEEK_SET);
  rays.resize(bytes / sizeof(Ray));
  if (fread(rays.data(), sizeof(Ray), rays.size(), f) != rays.size()) { fprintf(stderr, "short read %s\n", path.c_str()); exit(2); }
  fclose(f);
  return rays;
}

// Per ray: t of the closest hit (or 1 for "blocked" in occlusion queries), -1 for none.
using Answers = std::vector<float>;

static void fill(RTCRay& r, const Ray& in) {
  r.org_x = in.origin[0]; r.org_y = in.origin[1]; r.org_z = in.origin[2]; r.tnear = in.t_min;
  r.dir_x = in.direction[0]; r.dir_y = in.direction[1]; r.dir_z = in.direction[2]; r.time = 0.f;
  r.tfar = in.t_max; r.mask = 0xFFFFFFFFu; r.id = 0; r.flags = 0;
}

static void trace1(RTCScene scene, const Ray* rays, float* out, size_t n, bool occlusion) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (size_t i = 0; i < n; i++) {
    if (occlusion) {
      RTCRay r;
      fill(r, rays[i]);
      rtcOccluded1(scene, &ctx, &r);
      out[i] = r.tfar == -INFINITY ? 1.f : -1.f;
    } else {
      RTCRayHit rh;
      fill(rh.ray, rays[i]);
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &ctx, &rh);
      out[i] = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID ? rh.ray.tfar : -1.f;
    }
  }
}

// 16-ray packets of the rays at order[0..n) (ids into `rays`).
static void trace16(RTCScene scene, const Ray* rays, const uint32_t* order, float* out, size_t n, bool occlusion) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) int valid[16];
  alignas(64) RTCRayHit16 rh;
  for (size_t p = 0; p < n; p += 16) {
    for (int k = 0; k < 16; k++) {
      valid[k] = p + k < n ? -1 : 0;
      const Ray& in = rays[order[std::min(p + k, n - 1)]];
      rh.ray.org_x[k] = in.origin[0]; rh.ray.org_y[k] = in.origin[1]; rh.ray.org_z[k] = in.origin[2];
      rh.ray.tnear[k] = in.t_min;
      rh.ray.dir_x[k] = in.direction[0]; rh.ray.dir_y[k] = in.direction[1]; rh.ray.dir_z[k] = in.direction[2];
      rh.ray.time[k] = 0.f; rh.ray.tfar[k] = in.t_max; rh.ray.mask[k] = 0xFFFFFFFFu;
      rh.ray.id[k] = 0; rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID; rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    if (occlusion) rtcOccluded16(valid, scene, &ctx, &rh.ray);
    else rtcIntersect16(valid, scene, &ctx, &rh);
    for (int k = 0; k < 16 && p + k < n; k++) {
      float t = occlusion ? (rh.ray.tfar[k] == -INFINITY ? 1.f : -1.f)
                          : (rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID ? rh.ray.tfar[k] : -1.f);
      out[order[p + k]] = t;
    }
  }
}

// Splits [0, n) into chunks of 4096 handed out to `threads` threads (the caller is one).
template <class F> static double parallel(int threads, size_t n, F&& f) {
  const size_t chunk = 4096;
  std::atomic<size_t> next{0};
  auto work = [&] {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    for (size_t b; (b = next.fetch_add(chunk)) < n;) f(b, std::min(n, b + chunk));
  };
  double t0 = now_s();
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; t++) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return now_s() - t0;
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s MESH.obj DIR NAME [--reps N] [--threads T]\n", argv[0]);
    return 2;
  }
  int reps = 5, threads = 2;
  for (int a = 4; a + 1 < argc; a += 2) {
    if (!strcmp(argv[a], "--reps")) reps = std::max(1, atoi(argv[a + 1]));
    else if (!strcmp(argv[a], "--threads")) threads = std::max(1, atoi(argv[a + 1]));
    else { fprintf(stderr, "unknown option %s\n", argv[a]); return 2; }
  }
  const char* name = argv[3];
  Mesh mesh;
  if (!load_obj(argv[1], mesh)) { fprintf(stderr, "cannot load %s\n", argv[1]); return 2; }
  size_t triangles = mesh.indices.size() / 3;

  char config[64];
  snprintf(config, sizeof config, "threads=%d", threads);
  RTCDevice device = rtcNewDevice(config);
  if (!device) { fprintf(stderr, "rtcNewDevice failed\n"); return 3; }
  RTCScene scene = nullptr;
  std::vector<double> builds;
  for (int rep = 0; rep <= reps; rep++) {  // the first build warms the thread pool: untimed
    if (scene) rtcReleaseScene(scene);
    scene = rtcNewScene(device);
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, mesh.vertices.data(), 0, 12,
                               (mesh.vertices.size() - 1) / 3);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, mesh.indices.data(), 0, 12, triangles);
    rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_HIGH);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    double t0 = now_s();
    rtcCommitScene(scene);
    if (rep > 0) builds.push_back(now_s() - t0);
  }
  printf("{\"mesh\": \"%s\", \"triangles\": %zu, \"build_seconds\": %.6f, \"threads\": %d}\n", name, triangles,
         median(builds), threads);

  struct Set { const char* rays; const char* query; bool occlusion; };
  const Set sets[] = {{"camera", "closest", false}, {"camera", "any", true}, {"shadow", "any", true},
                      {"bounce", "closest", false}};
  for (const Set& s : sets) {
    std::vector<Ray> rays = load_rays(std::string(argv[2]) + "/" + name + "_" + s.rays + ".rays");
    size_t n = rays.size();
    // Packets: camera rays (a square image, row-major) in 4x4 pixel tiles; other sets as
    // written (in the camera's pixel order, so neighbours are neighbours).
    std::vector<uint32_t> order(n);
    size_t side = (size_t)std::llround(std::sqrt((double)n));
    if (!strcmp(s.rays, "camera") && side * side == n && side % 4 == 0) {
      size_t k = 0;
      for (size_t ty = 0; ty < side; ty += 4)
        for (size_t tx = 0; tx < side; tx += 4)
          for (size_t y = 0; y < 4; y++)
            for (size_t x = 0; x < 4; x++) order[k++] = (uint32_t)((ty + y) * side + tx + x);
    } else {
      for (size_t i = 0; i < n; i++) order[i] = (uint32_t)i;
    }
    for (int width : {1, 16}) {
      Answers out(n, -1.f);
      std::vector<double> times;
      for (int rep = 0; rep <= reps; rep++) {
        double t = parallel(threads, width == 1 ? n : (n + 15) / 16, [&](size_t b, size_t e) {
          if (width == 1) trace1(scene, rays.data() + b, out.data() + b, e - b, s.occlusion);
          else trace16(scene, rays.data(), order.data() + 16 * b, out.data(), std::min(n, 16 * e) - 16 * b, s.occlusion);
        });
        if (rep > 0) times.push_back(t);
      }
      size_t hits = 0;
      double sum_t = 0;
      for (float t : out)
        if (t >= 0) { hits++; sum_t += t; }
      double sec = median(times);
      printf("{\"mesh\": \"%s\", \"rays\": \"%s\", \"query\": \"%s\", \"method\": \"%s\", \"ray_count\": %zu, "
             "\"seconds\": %.6f, \"mrays_per_s\": %.3f, \"hits\": %zu, \"sum_t\": %.3f}\n",
             name, s.rays, s.query, width == 1 ? "rtcIntersect1" : "packets16", n, sec, n / sec * 1e-6, hits, sum_t);
      fflush(stdout);
    }
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
  return 0;
}
