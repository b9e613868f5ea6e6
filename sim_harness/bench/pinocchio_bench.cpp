// pinocchio_bench.cpp -- times Pinocchio's equivalents of the functions wbcgen generates.
//
// One binary serves every robot: the URDF, the state and the frames are given at run time.
//
//   pinocchio_bench URDF STATE_FILE OUT_FILE REPEATS TARGET_US NAME [FRAME=IDENT=TYPE ...]
//   pinocchio_bench URDF STATE_FILE OUT_FILE count N NAME [FRAME=IDENT=TYPE ...]
//
//   URDF        loaded with pinocchio::urdf::buildModel(URDF, JointModelFreeFlyer(), model)
//   STATE_FILE  text lines "qp n x1 .. xn", "v n ...", "a n ..." (qp: Pinocchio's q, i.e. a
//               continuous joint as (cos, sin))
//   OUT_FILE    the value of every quantity at the state ("fname count x1 .. xcount", column-major),
//               written once before timing so the caller can cross-check against the generated code
//   REPEATS     number of timed loops per entry; TARGET_US: duration aimed at for one loop
//   NAME        robot name: results are labelled NAME_mass_matrix, NAME_IDENT_jacobian, ...
//   FRAME=IDENT=TYPE  URDF frame name, its C identifier, and BODY | JOINT | FIXED_JOINT (JOINT falls
//               back to FIXED_JOINT when no movable joint has that name)
//
// stdout: one line per entry, "label<TAB>calls_per_loop<TAB>us_1 us_2 .. us_REPEATS" (µs per call).
// With "count N" nothing is timed: each entry is called once (warm-up), then N times inside one call of
// count_entry(), for valgrind --tool=callgrind --toggle-collect=count_entry --dump-after=count_entry
// (one profile part per entry); stdout lists the labels in that order, one a line.
// Built once by sim_harness/bench/dynamics.py against pin's shipped libpinocchio_default.so and
// cached in ~/.cache/wbcgen/.
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>

#include <time.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace pin = pinocchio;

static double now_s()
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static bool read_state(const char * path, Eigen::VectorXd & qp, Eigen::VectorXd & v, Eigen::VectorXd & a)
{
  std::ifstream in(path);
  std::string line;
  bool got_q = false, got_v = false, got_a = false;
  while (std::getline(in, line))
  {
    std::istringstream ss(line);
    std::string key;
    long n = 0;
    if (!(ss >> key >> n) || n < 0)
      continue;
    Eigen::VectorXd x(n);
    for (long i = 0; i < n; ++i)
      ss >> x[i];
    if (key == "qp") { qp = x; got_q = true; }
    else if (key == "v") { v = x; got_v = true; }
    else if (key == "a") { a = x; got_a = true; }
  }
  return got_q && got_v && got_a;
}

struct Entry
{
  std::string label;
  std::function<void()> call;
};

static volatile double g_sink;

// The only code callgrind collects in count mode (noinline: one symbol to toggle on).
extern "C" __attribute__((noinline)) void count_entry(const Entry * e, long n)
{
  for (long i = 0; i < n; ++i)
    e->call();
}

int main(int argc, char ** argv)
{
  if (argc < 7)
  {
    std::fprintf(stderr, "usage: %s URDF STATE OUT REPEATS TARGET_US NAME [FRAME=IDENT=TYPE ...]\n", argv[0]);
    return 2;
  }
  const std::string urdf = argv[1];
  const int repeats = std::atoi(argv[4]) > 0 ? std::atoi(argv[4]) : 1;
  const double target_s = (std::atof(argv[5]) > 0 ? std::atof(argv[5]) : 2000.0) * 1e-6;
  const std::string name = argv[6];

  pin::Model model;
  pin::urdf::buildModel(urdf, pin::JointModelFreeFlyer(), model);
  pin::Data data(model);

  Eigen::VectorXd qp, v, a;
  if (!read_state(argv[2], qp, v, a) || qp.size() != model.nq || v.size() != model.nv || a.size() != model.nv)
  {
    std::fprintf(stderr, "pinocchio_bench: bad state file %s (model nq=%d nv=%d)\n", argv[2], (int)model.nq,
                 (int)model.nv);
    return 2;
  }
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.nv);

  struct Frame { std::string urdf, ident; pin::FrameIndex id; };
  std::vector<Frame> frames;
  for (int i = 7; i < argc; ++i)
  {
    std::string s = argv[i];
    size_t p1 = s.find('='), p2 = s.rfind('=');
    if (p1 == std::string::npos || p2 == p1)
    {
      std::fprintf(stderr, "pinocchio_bench: frame argument must be FRAME=IDENT=TYPE, got %s\n", argv[i]);
      return 2;
    }
    std::string fname = s.substr(0, p1), ident = s.substr(p1 + 1, p2 - p1 - 1), type = s.substr(p2 + 1);
    // JOINT means "a joint frame": a movable joint's if it exists, else the fixed joint's.
    pin::FrameType ft = type == "JOINT" ? pin::JOINT : type == "FIXED_JOINT" ? pin::FIXED_JOINT : pin::BODY;
    if (ft == pin::JOINT && !model.existFrame(fname, ft))
      ft = pin::FIXED_JOINT;
    if (!model.existFrame(fname, ft))
    {
      std::fprintf(stderr, "pinocchio_bench: no frame %s of type %s\n", fname.c_str(), type.c_str());
      return 2;
    }
    frames.push_back({fname, ident, model.getFrameId(fname, ft)});
  }

  // ---- reference values at the state (written once, untimed) ----
  {
    std::ofstream out(argv[3]);
    out.precision(17);
    auto put = [&](const std::string & label, const Eigen::MatrixXd & m) {
      out << label << ' ' << m.size();
      for (Eigen::Index i = 0; i < m.size(); ++i)
        out << ' ' << m.data()[i];   // Eigen is column-major, as CasADi
      out << '\n';
    };
    Eigen::MatrixXd M = pin::crba(model, data, qp);
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    put(name + "_mass_matrix", M);
    put(name + "_nonlinear_effects", pin::nonLinearEffects(model, data, qp, v));
    put(name + "_gravity", pin::computeGeneralizedGravity(model, data, qp));
    put(name + "_inverse_dynamics", pin::rnea(model, data, qp, v, a));
    put(name + "_com", pin::centerOfMass(model, data, qp, false));
    put(name + "_centroidal_map", pin::computeCentroidalMap(model, data, qp));
    pin::computeCentroidalMomentumTimeVariation(model, data, qp, v, zero);
    put(name + "_centroidal_bias", data.dhg.toVector());
    pin::ccrba(model, data, qp, v);
    Eigen::Matrix<double, 6, 6> Ig = data.Ig.matrix();
    put(name + "_centroidal_inertia", Ig);
    put(name + "_centroidal_jacobian", Eigen::MatrixXd(Ig.inverse() * data.Ag));
    pin::forwardKinematics(model, data, qp, v, zero);
    pin::updateFramePlacements(model, data);
    for (const Frame & f : frames)
    {
      put(name + "_" + f.ident + "_position", data.oMf[f.id].translation());
      put(name + "_" + f.ident + "_rotation", data.oMf[f.id].rotation());
      pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, model.nv);
      pin::computeFrameJacobian(model, data, qp, f.id, pin::LOCAL_WORLD_ALIGNED, J);
      put(name + "_" + f.ident + "_jacobian", J);
      pin::forwardKinematics(model, data, qp, v, zero);
      put(name + "_" + f.ident + "_jdot_v",
          pin::getFrameClassicalAcceleration(model, data, f.id, pin::LOCAL_WORLD_ALIGNED).toVector());
    }
  }

  // ---- timed entries: the cheapest Pinocchio route to the same quantity ----
  std::vector<Entry> entries;
  entries.push_back({name + "_mass_matrix", [&] { g_sink = pin::crba(model, data, qp)(0, 0); }});
  entries.push_back({name + "_mass_matrix[WORLD]", [&] {
    g_sink = pin::crba(model, data, qp, pin::Convention::WORLD)(0, 0); }});
  entries.push_back({name + "_nonlinear_effects", [&] { g_sink = pin::nonLinearEffects(model, data, qp, v)[0]; }});
  entries.push_back({name + "_gravity", [&] { g_sink = pin::computeGeneralizedGravity(model, data, qp)[0]; }});
  entries.push_back({name + "_inverse_dynamics", [&] { g_sink = pin::rnea(model, data, qp, v, a)[0]; }});
  entries.push_back({name + "_com", [&] { g_sink = pin::centerOfMass(model, data, qp, false)[0]; }});
  entries.push_back({name + "_centroidal_map", [&] { g_sink = pin::computeCentroidalMap(model, data, qp)(0, 0); }});
  // dA_G v: a = 0 in computeCentroidalMomentumTimeVariation gives it directly (cheapest route);
  // computeCentroidalMapTimeVariation (dA_G, then the product) is timed as an extra entry.
  entries.push_back({name + "_centroidal_bias", [&] {
    g_sink = pin::computeCentroidalMomentumTimeVariation(model, data, qp, v, zero).linear()[0]; }});
  Eigen::Matrix<double, 6, 1> h6;
  entries.push_back({name + "_centroidal_bias[dAg]", [&] {
    pin::computeCentroidalMapTimeVariation(model, data, qp, v);
    h6.noalias() = data.dAg * v;
    g_sink = h6[0]; }});
  entries.push_back({name + "_centroidal_inertia", [&] { pin::ccrba(model, data, qp, v); g_sink = data.Ig.mass(); }});
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jg(6, model.nv);
  entries.push_back({name + "_centroidal_jacobian", [&] {
    pin::ccrba(model, data, qp, v);
    Jg.noalias() = data.Ig.matrix().inverse() * data.Ag;
    g_sink = Jg(0, 0); }});
  pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, model.nv);
  for (const Frame & f : frames)
  {
    const pin::FrameIndex id = f.id;
    const std::string base = name + "_" + f.ident;
    entries.push_back({base + "_position", [&, id] {
      pin::forwardKinematics(model, data, qp);
      g_sink = pin::updateFramePlacement(model, data, id).translation()[0]; }});
    entries.push_back({base + "_rotation", [&, id] {
      pin::forwardKinematics(model, data, qp);
      g_sink = pin::updateFramePlacement(model, data, id).rotation()(0, 0); }});
    entries.push_back({base + "_jacobian", [&, id] {
      pin::computeFrameJacobian(model, data, qp, id, pin::LOCAL_WORLD_ALIGNED, J);
      g_sink = J(0, 0); }});
    entries.push_back({base + "_jdot_v", [&, id] {
      pin::forwardKinematics(model, data, qp, v, zero);
      g_sink = pin::getFrameClassicalAcceleration(model, data, id, pin::LOCAL_WORLD_ALIGNED).linear()[0]; }});
  }
  entries.push_back({"M + nonlinear effects", [&] {
    g_sink = pin::crba(model, data, qp)(0, 0);
    g_sink = pin::nonLinearEffects(model, data, qp, v)[0]; }});

  if (std::string(argv[4]) == "count")
  {
    const long n = std::atol(argv[5]) > 0 ? std::atol(argv[5]) : 1;
    for (const Entry & e : entries)
    {
      e.call();
      count_entry(&e, n);
      std::printf("%s\n", e.label.c_str());
    }
    return 0;
  }

  // ---- calibrate: calls per loop so that one loop lasts about TARGET_US ----
  std::vector<long> ncalls(entries.size());
  for (size_t k = 0; k < entries.size(); ++k)
  {
    long n = 1;
    for (int i = 0; i < 16; ++i)
      entries[k].call();   // warm-up
    for (;;)
    {
      double t0 = now_s();
      for (long i = 0; i < n; ++i)
        entries[k].call();
      double dt = now_s() - t0;
      if (dt > 0.2 * target_s || n > (1L << 26))
      {
        long want = (long)(n * target_s / (dt > 1e-9 ? dt : 1e-9));
        ncalls[k] = want < 1 ? 1 : want;
        break;
      }
      n *= 4;
    }
  }

  // ---- time: repeats are the outer loop, so every entry sees the same machine noise ----
  std::vector<std::vector<double>> us(entries.size(), std::vector<double>(repeats));
  for (int r = 0; r < repeats; ++r)
    for (size_t k = 0; k < entries.size(); ++k)
    {
      const long n = ncalls[k];
      double t0 = now_s();
      for (long i = 0; i < n; ++i)
        entries[k].call();
      us[k][r] = (now_s() - t0) * 1e6 / (double)n;
    }

  for (size_t k = 0; k < entries.size(); ++k)
  {
    std::printf("%s\t%ld\t", entries[k].label.c_str(), ncalls[k]);
    for (int r = 0; r < repeats; ++r)
      std::printf(r ? " %.6f" : "%.6f", us[k][r]);
    std::printf("\n");
  }
  return 0;
}
