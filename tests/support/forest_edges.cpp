#include "tests/support/forest_edges.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace aerobatch::testing {

Worlds forest_batch(Backend b) {
  Worlds w;
  w.maps.push_back(build_named_map(b, NamedMap::kForestSparse));
  w.maps.push_back(build_named_map(b, NamedMap::kForestDense));
  std::vector<float> all;
  for (const MapWorld& m : w.maps) {
    w.host.push_back(m.esdf.to_host());
    all.insert(all.end(), w.host.back().begin(), w.host.back().end());
  }
  w.esdf = buffer_from_host(b, all);
  return w;
}

EsdfBatchView view_of(const Worlds& w) {
  EsdfBatchView v = w.maps[0].view();
  v.distance_m = w.esdf.data();
  v.n_envs = int64_t(w.maps.size());
  return v;
}

std::vector<GridFormViews> grid_form_views(const EsdfBatchView& cpu, const EsdfBatchView& gpu) {
  std::vector<GridFormViews> out;
  for (const bool thin : {false, true})
    for (const float res : {cpu.resolution_m, 0.3f}) {
      GridFormViews f{std::string(thin ? "nx 1" : "wide") + ", res " + std::to_string(res), cpu,
                      gpu};
      for (EsdfBatchView* v : {&f.cpu, &f.gpu}) {
        v->resolution_m = res;
        if (thin) v->shape = GridShape{1, v->shape.ny * v->shape.nx, v->shape.nz};
      }
      out.push_back(f);
    }
  return out;
}

void expect_same_results(const EdgeResults& r, const EdgeResults& want, const std::string& what) {
  EXPECT_EQ(r.free, want.free) << what;
  EXPECT_EQ(r.free_length_m, want.free_length_m) << what;
  EXPECT_EQ(r.samples, want.samples) << what;
}

EdgeSet window_wall_edges(int n, uint32_t seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  EdgeSet e;
  for (int i = 0; i < n; ++i) {
    const double y0 = 11 + 8 * u(g), z0 = 2 + 8 * u(g), y1 = y0 + (u(g) - 0.5),
                 z1 = z0 + (u(g) - 0.5);
    const double half = 0.1 + 1.9 * u(g);
    e.a.push_back(make_vec3(float(20 - half), float(y0), float(z0)));
    e.b.push_back(make_vec3(float(20 + half), float(y1), float(z1)));
    e.env.push_back(0);
  }
  return e;
}

WindowMap window_map(Backend b) {
  WindowMap w{build_named_map(b, NamedMap::kWindow), {}};
  w.host = w.map.esdf.to_host();
  return w;
}

std::vector<DenseGrid> WindowMap::grids() const {
  const GridShape& n = map.spec.shape;
  const Vec3 o = map.view().origin_m;
  return {DenseGrid{host.data(),
                    n.nx,
                    n.ny,
                    n.nz,
                    double(map.view().resolution_m),
                    {double(o.x), double(o.y), double(o.z)}}};
}

EdgeSet forest_edges(int64_t n_random, uint32_t seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> ux(0.0, 39.5), uz(0.0, 11.5), ul(0.05, 4.0), un(-1.0, 1.0),
      uu(0.0, 1.0);
  EdgeSet e;
  for (int64_t i = 0; i < n_random; ++i) {
    const Vec3 a = make_vec3(float(ux(g)), float(ux(g)), float(uz(g)));
    double dx = un(g), dy = un(g), dz = 0.3 * un(g);
    const double s = ul(g) / std::sqrt(dx * dx + dy * dy + dz * dz + 1e-12);
    e.a.push_back(a);
    e.b.push_back(make_vec3(float(a.x + dx * s), float(a.y + dy * s), float(a.z + dz * s)));
    e.env.push_back(int32_t(i & 1));
  }
  // grazing: horizontal edges passing each cylinder at radius + clearance + delta, |delta| small
  const double clearance = 0.35;
  for (int env = 0; env < 2; ++env) {
    const std::vector<Cylinder> cyl =
        named_map_cylinders(env == 0 ? NamedMap::kForestSparse : NamedMap::kForestDense);
    for (const Cylinder& c : cyl)
      for (int k = 0; k < 200; ++k) {
        const double ang = 2.0 * M_PI * uu(g);
        const double delta = (uu(g) - 0.5) * 0.6;  // -0.3 .. 0.3 m about tangency
        const double off = double(c.radius_m) + clearance + delta;
        const double px = c.x_m + off * std::cos(ang), py = c.y_m + off * std::sin(ang);
        const double tx = -std::sin(ang), ty = std::cos(ang);  // tangent direction
        const double half = 0.2 + 1.8 * uu(g), z = 0.5 + 10.5 * uu(g);
        const double shift = (uu(g) - 0.5) * half;
        e.a.push_back(
            make_vec3(float(px + tx * (shift - half)), float(py + ty * (shift - half)), float(z)));
        e.b.push_back(
            make_vec3(float(px + tx * (shift + half)), float(py + ty * (shift + half)), float(z)));
        e.env.push_back(env);
      }
  }
  return e;
}

int64_t expect_sound(const EdgeSet& e, const EdgeResults& r, const std::vector<DenseGrid>& grids,
                     double clearance) {
  int64_t free = 0;
  for (size_t i = 0; i < e.a.size(); ++i) {
    if (!r.free[i]) continue;
    ++free;
    const double m = dense_min_along(grids[size_t(e.env[i])], d3(e.a[i]), d3(e.b[i]));
    EXPECT_GE(m, clearance - kRoundingM) << "edge " << i << " certified free, dense min " << m;
    if (m < clearance - kRoundingM) return free;
  }
  return free;
}

std::vector<DenseGrid> dense_grids(const Worlds& w) {
  std::vector<DenseGrid> grids;
  for (size_t i = 0; i < w.host.size(); ++i) {
    const MapWorld& m = w.maps[i];
    const Vec3 o = m.view().origin_m;
    grids.push_back(DenseGrid{w.host[i].data(),
                              m.spec.shape.nx,
                              m.spec.shape.ny,
                              m.spec.shape.nz,
                              double(m.view().resolution_m),
                              {double(o.x), double(o.y), double(o.z)}});
  }
  return grids;
}

VerdictComparison compare_verdicts(const EdgeResults& r, const EdgeResults& ref, size_t n_random) {
  VerdictComparison c;
  for (size_t i = 0; i < r.free.size(); ++i) {
    if (i >= n_random) c.grazing_free += r.free[i];
    c.differ += r.free[i] != ref.free[i];
    c.samples += r.samples[i];
    c.ref_samples += ref.samples[i];
  }
  return c;
}

}  // namespace aerobatch::testing
