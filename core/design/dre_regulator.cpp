#include "core/design/dre_regulator.hpp"

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <string>

#include "core/config/toml_reader.hpp"
#include "core/numerics/discretize.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/riccati.hpp"
#include "core/numerics/spectral_split.hpp"
#include "core/util/error.hpp"

namespace amb::control {
namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;

std::string fmt(double v) { return config::format_number(v); }

[[noreturn]] void bad_option(const std::string& key, double value, const std::string& why) {
  throw ConfigError("controller.regulator." + key + " = " + fmt(value) + ": " + why);
}

double to_rpm(double w) { return w * 60.0 / (2.0 * std::numbers::pi); }

/// Orthonormal rows spanning the null space of M (rows of V of M's SVD beyond its rank).
MatrixXd null_rows(const MatrixXd& M, double tol) {
  const long n = M.cols();
  if (M.rows() == 0) return MatrixXd::Identity(n, n);
  Eigen::JacobiSVD<MatrixXd> svd(M, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  long rank = 0;
  for (long i = 0; i < sv.size(); ++i)
    if (sv[i] > tol * std::max(1.0, sv[0])) ++rank;
  return svd.matrixV().rightCols(n - rank).transpose();
}

}  // namespace

DreNormalForm dre_normal_form(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Ce, const MatrixXd& De,
                              const MatrixXd& P) {
  const long n = A.rows(), m = B.cols(), p = Ce.rows(), s = P.cols();
  if (p != m) {
    throw ConfigError("DRE normal form: " + std::to_string(p) + " regulated outputs and " +
                      std::to_string(m) + " inputs; Assumption 5 needs as many of each here");
  }
  DreNormalForm nf;
  nf.relative_degree.assign(static_cast<std::size_t>(p), 0);
  MatrixXd Gbar, Lbar, Tbar_x, Thbar, Ebar;
  const double De_norm = De.norm();
  if (De_norm > 0.0) {
    // Relative degree 0 on every output: e = Ce x + De u, so u = De^{-1}(e - Ce x) and the zero dynamics
    // (e as their input) are x' = (A - B De^{-1} Ce) x + B De^{-1} e + P w.
    const Eigen::JacobiSVD<MatrixXd> svd(De);
    const double smin = svd.singularValues().tail(1)(0), smax = svd.singularValues()(0);
    if (!(smin > 1e-10 * smax)) {
      throw ConfigError(
          "DRE normal form (Assumption 5): the feedthrough De is neither invertible nor zero "
          "(singular values " +
          fmt(smax) + " ... " + fmt(smin) + "): a mixed relative degree is not supported");
    }
    const MatrixXd Dinv = De.inverse();
    Gbar = A - B * Dinv * Ce;
    Lbar = B * Dinv;
    Thbar = P;
    Tbar_x = MatrixXd::Identity(n, n);
    nf.Psi = De;
    nf.N = MatrixXd::Zero(p, s);
    nf.Mz = MatrixXd::Zero(p, 0);
    Ebar = Ce;
  } else {
    // tau_1^i = C_i, tau_{j+1}^i = tau_j^i A until tau_j^i B != 0 (4.28).
    std::vector<MatrixXd> rows(static_cast<std::size_t>(p));
    MatrixXd low(0, n), Psi(p, m), last(p, n);
    int r = 0;
    const double Bn = std::max(B.norm(), 1e-300);
    for (long i = 0; i < p; ++i) {
      Eigen::RowVectorXd tau = Ce.row(i);
      int ri = 0;
      for (int j = 1; j <= n; ++j) {
        const double tb = (tau * B).norm();
        if (tb > 1e-9 * tau.norm() * Bn) {
          ri = j;
          break;
        }
        if ((tau * P).norm() > 1e-9 * tau.norm() * std::max(P.norm(), 1e-300)) {
          throw ConfigError(
              "DRE normal form: the exosystem enters output " + std::to_string(i) +
              " within its relative degree (C_i A^" + std::to_string(j - 1) +
              " P != 0 before the input appears): T^w would depend on the speed; not supported");
        }
        low.conservativeResize(low.rows() + 1, n);
        low.row(low.rows() - 1) = tau;
        tau = tau * A;
      }
      if (ri == 0) {
        throw ConfigError("DRE normal form (Assumption 5): output " + std::to_string(i) +
                          " has no relative degree (C_i A^j B = 0 for every j < n = " + std::to_string(n) +
                          ")");
      }
      nf.relative_degree[static_cast<std::size_t>(i)] = ri;
      r += ri;
      Psi.row(i) = tau * B;
      last.row(i) = tau;
    }
    const Eigen::FullPivLU<MatrixXd> plu(Psi);
    if (plu.rank() < p) {
      throw ConfigError("DRE normal form (Assumption 5): Psi = [tau_r B] has rank " +
                        std::to_string(plu.rank()) + " < " + std::to_string(p) +
                        " (the outputs' highest derivatives depend on the inputs "
                        "in fewer directions than there are outputs)");
    }
    // zeta in the order output by output, derivative by derivative: tau_1^1 .. tau_r1^1, tau_1^2 ...
    MatrixXd Tz(r, n);
    long at = 0, li = 0;
    for (long i = 0; i < p; ++i) {
      const int ri = nf.relative_degree[static_cast<std::size_t>(i)];
      for (int j = 0; j < ri - 1; ++j) Tz.row(at++) = low.row(li++);
      Tz.row(at++) = last.row(i);
    }
    // beta_bar: rows with v B = 0 and orthogonal to the lower tau rows (their complement in null(B')).
    MatrixXd cons(m + low.rows(), n);
    cons.topRows(m) = B.transpose();
    cons.bottomRows(low.rows()) = low;
    const MatrixXd N0 = null_rows(cons, 1e-10);
    if (N0.rows() != n - r) {
      throw ConfigError("DRE normal form (Assumption 5): the complement of the relative-degree rows has " +
                        std::to_string(N0.rows()) + " dimensions, not n - r = " + std::to_string(n - r));
    }
    Tbar_x = MatrixXd(n, n);
    Tbar_x.topRows(n - r) = N0;
    Tbar_x.bottomRows(r) = Tz;
    const Eigen::FullPivLU<MatrixXd> tlu(Tbar_x);
    if (!tlu.isInvertible()) throw ConfigError("DRE normal form (Assumption 5): T^x is singular");
    const MatrixXd Tinv = tlu.inverse();
    const MatrixXd Az = Tbar_x * A * Tinv;
    Gbar = Az.topLeftCorner(n - r, n - r);
    Lbar = Az.topRightCorner(n - r, r);
    Thbar = N0 * P;
    const MatrixXd EM = last * A * Tinv;
    Ebar = EM.leftCols(n - r);
    nf.Mz = EM.rightCols(r);
    nf.N = last * P;
    nf.Psi = Psi;
    // With every r_i = 1 zeta is e, Lambda's input; else Lambda (from zeta) is kept for the record.
  }
  // Assumption 6: the zero dynamics split into anti-stable and stable parts.
  const long nz = Gbar.rows();
  const double alpha = -1e-8 * std::max(1.0, Gbar.norm());
  const numerics::SpectralSplit split = numerics::split_spectrum(Gbar, alpha);
  nf.anti_stable = split.anti_stable;
  const MatrixXd& Tb = split.U_inv;
  nf.Gamma = MatrixXd::Zero(nz, nz);
  nf.Gamma.topLeftCorner(split.anti_stable, split.anti_stable) = split.A_a;
  nf.Gamma.bottomRightCorner(nz - split.anti_stable, nz - split.anti_stable) = split.A_s;
  nf.Lambda = Tb * Lbar;
  nf.Theta = Tb * Thbar;
  // Tx = diag(T^beta, I) Tbar_x; r = 0: E maps beta to e's x part.
  MatrixXd D = MatrixXd::Identity(n, n);
  D.topLeftCorner(nz, nz) = Tb;
  nf.Tx = D * Tbar_x;
  nf.Tw = MatrixXd::Zero(n, s);
  nf.E = Ebar * split.U;
  return nf;
}

DreRegulatorResult design_dre_regulator(const OutputRegulatorProblem& problem, const DreRegulatorOptions& o) {
  const UnbalanceRegulatorOptions& b = o.base;
  problem.plant.validate();
  const MatrixXd &A = problem.plant.A, &B = problem.plant.B, &Cy = problem.plant.C;
  const long n = A.rows(), m = B.cols(), p = Cy.rows(), sw = problem.S.rows();
  if (problem.P.rows() != n || problem.P.cols() != sw || problem.Ce.cols() != n || problem.De.cols() != m ||
      problem.K.rows() != m || problem.K.cols() != n || p != m || sw % 2 != 0) {
    throw std::invalid_argument("design_dre_regulator: the problem's matrices do not agree in size");
  }
  if (b.loop_delay_steps < 1 || b.loop_delay_steps > 1000)
    bad_option("design_loop_delay_steps", b.loop_delay_steps, "must be in [1, 1000]");
  if (!(b.sample_time_s > 0.0)) bad_option("sample_time_s", b.sample_time_s, "must be > 0");
  if (!(b.exosystem_noise > 0.0)) bad_option("exosystem_noise", b.exosystem_noise, "must be > 0");
  if (!(o.min_speed_rad_s > 0.0)) bad_option("min_speed_rpm", to_rpm(o.min_speed_rad_s), "must be > 0");
  if (!(o.max_speed_rad_s >= o.min_speed_rad_s))
    bad_option("max_speed_rpm", to_rpm(o.max_speed_rad_s), "must be >= min_speed_rpm");
  if (o.method == DreMethod::kTable && !(o.table_step_rad_s > 0.0))
    bad_option("table_step_rpm", to_rpm(o.table_step_rad_s), "must be > 0 with method = \"table\"");
  if (!(o.min_decay_rad_s > 0.0)) bad_option("min_decay_rad_s", o.min_decay_rad_s, "must be > 0");
  if (o.schedule_points < 1 || o.schedule_points > 200)
    bad_option("schedule_points", o.schedule_points, "must be in [1, 200]");
  const double W = b.design_speed_rad_s;
  if (!(W > 0.0)) bad_option("design_speed_rpm", to_rpm(W), "must be > 0");
  const MatrixXd S1 = problem.S / W;
  const int planes = static_cast<int>(sw / 2);
  for (int j = 0; j < planes; ++j) {
    MatrixXd J = MatrixXd::Zero(sw, sw);
    J(2 * j, 2 * j + 1) = -1.0;
    J(2 * j + 1, 2 * j) = 1.0;
    if ((S1.block(2 * j, 2 * j, 2, 2) - J.block(2 * j, 2 * j, 2, 2)).norm() > 1e-12)
      throw std::invalid_argument("design_dre_regulator: the exosystem must be rotating planes [0 -W; W 0]");
  }

  DreRegulatorResult r;
  r.problem = problem;
  DreNormalForm& nf = r.normal_form;
  nf = dre_normal_form(A, B, problem.Ce, problem.De, problem.P);
  const long nz = nf.zero_dynamics(), k = nf.anti_stable;
  const bool rd0 = problem.De.norm() > 0.0;
  bool all_one = true;
  for (int ri : nf.relative_degree) all_one = all_one && ri == 1;
  const bool bounded = o.bounded_anti_stable;
  if (k > 0 && !bounded && !rd0 && !all_one) {
    throw ConfigError(
        "DRE regulator: " + std::to_string(k) +
        " anti-stable zero dynamics with a relative degree above 1: K_r of (4.34) needs zeta = e "
        "(relative degree 0 or 1 on every output)");
  }
  // K_r on the anti-stable part (4.36)-(4.42).
  r.K_r = MatrixXd::Zero(p, nz);
  if (k > 0 && !bounded) {
    const MatrixXd Ga = nf.Gamma.topLeftCorner(k, k), La = nf.Lambda.topRows(k), Tha = nf.Theta.topRows(k);
    r.desired_poles = numerics::mirrored_poles(Ga, o.min_decay_rad_s);
    // The dissertation starts from U = 1 (every entry); a symmetric plant (the rotor's x and y planes)
    // can make that start's V singular, so a seeded random start follows.
    std::mt19937 gen(17);
    std::uniform_real_distribution<double> uni(0.5, 1.5);
    MatrixXd U0 = MatrixXd::Ones(p, k);
    for (int attempt = 0;; ++attempt) {
      try {
        r.kr = numerics::minimize_h2_pole_assignment(Ga, La, Tha, r.desired_poles, U0, o.h2);
        break;
      } catch (const std::runtime_error& e) {
        if (attempt >= 3) {
          std::string ev;
          const Eigen::VectorXcd g = Ga.eigenvalues(), w = r.desired_poles.eigenvalues();
          for (long i = 0; i < k; ++i)
            ev += " " + fmt(g[i].real()) + (g[i].imag() >= 0 ? "+" : "") + fmt(g[i].imag()) + "i";
          std::string dp;
          for (long i = 0; i < k; ++i)
            dp += " " + fmt(w[i].real()) + (w[i].imag() >= 0 ? "+" : "") + fmt(w[i].imag()) + "i";
          throw ConfigError(std::string("DRE regulator: no stabilizing K_r for the ") + std::to_string(k) +
                            " anti-stable zero dynamics (eigenvalues" + ev + "; desired poles" + dp +
                            "): " + e.what());
        }
        for (long i = 0; i < U0.size(); ++i) U0.data()[i] = uni(gen);
      }
    }
    r.K_r.leftCols(k) = r.kr.K;
  }
  r.F = nf.Gamma + nf.Lambda * r.K_r;
  if (!bounded && nz > 0 && !(r.F.eigenvalues().real().maxCoeff() < 0.0)) {
    throw ConfigError(
        "DRE regulator: no stabilizing K_r: Gamma + Lambda K_r has an eigenvalue with real part " +
        fmt(r.F.eigenvalues().real().maxCoeff()));
  }
  // F's eigenvectors.
  DreDesign& d = r.design;
  d.planes = planes;
  MatrixXcd V = MatrixXcd::Identity(nz, nz);
  if (nz > 0) {
    const Eigen::EigenSolver<MatrixXd> es(r.F);
    d.mode = es.eigenvalues();
    V = es.eigenvectors();
    if (bounded) {
      // The modes the spectral split called anti-stable (its threshold) take their bounded solution.
      const double alpha = -1e-8 * std::max(1.0, nf.Gamma.norm());
      d.bounded.assign(static_cast<std::size_t>(nz), 0);
      int count = 0;
      for (long i = 0; i < nz; ++i) {
        if (d.mode[i].real() >= alpha) {
          d.bounded[static_cast<std::size_t>(i)] = 1;
          ++count;
        }
      }
      if (count != k) {
        throw ConfigError("DRE regulator (anti_stable = \"bounded\"): " + std::to_string(count) +
                          " of the zero dynamics' modes are anti-stable, the spectral split found " +
                          std::to_string(k));
      }
    }
    const Eigen::JacobiSVD<MatrixXcd> svd(V);
    r.mode_conditioning = svd.singularValues()(0) / svd.singularValues().tail(1)(0);
    if (!(r.mode_conditioning < 1e10)) {
      throw ConfigError(
          "DRE regulator: Gamma + Lambda K_r is too close to defective (eigenvector condition " +
          fmt(r.mode_conditioning) + ") for the modal DRE");
    }
  } else {
    d.mode = Eigen::VectorXcd(0);
  }
  const MatrixXcd Vinv = nz > 0 ? MatrixXcd(V.inverse()) : MatrixXcd(0, 0);
  d.theta = MatrixXcd(nz, planes);
  for (int j = 0; j < planes; ++j) {
    const Eigen::VectorXcd th = nf.Theta.col(2 * j).cast<std::complex<double>>() +
                                std::complex<double>(0, 1) * nf.Theta.col(2 * j + 1);
    d.theta.col(j) = Vinv * th;
  }
  // Pi = Tx^{-1} [Pi_beta; zeta part], R (4.32) with K_r.
  const MatrixXd Txi = nf.Tx.inverse();
  const long rsum = n - nz;
  MatrixXd Wb = MatrixXd::Zero(n, nz), GR(m, nz);
  d.R0 = MatrixXd::Zero(m, sw);
  if (rd0) {
    Wb = Txi;  // beta = Tx x
    const MatrixXd Dinv = problem.De.inverse();
    GR = Dinv * (r.K_r - problem.Ce * Wb);
  } else {
    MatrixXd stack = MatrixXd::Zero(n, nz);
    stack.topRows(nz).setIdentity();
    if (all_one && rsum > 0) stack.bottomRows(rsum) = r.K_r;  // zeta = e = K_r beta
    Wb = Txi * stack;
    const MatrixXd Psi_inv = nf.Psi.inverse();
    const MatrixXd MK = all_one ? MatrixXd(nf.Mz * r.K_r) : MatrixXd::Zero(p, nz);
    GR = Psi_inv * (r.K_r * r.F - nf.E - MK);
    d.R0 = Psi_inv * (r.K_r * nf.Theta - nf.N);
  }
  d.W = Wb.cast<std::complex<double>>() * V;
  d.H_R = GR.cast<std::complex<double>>() * V;

  // The sampled observer and the predictor.
  const double Ts = b.sample_time_s;
  const int L = b.loop_delay_steps;
  const long sd = b.disturbance_noise > 0.0 ? m : 0, s = sw + sd;
  {
    const auto dz = numerics::c2d_zoh(A, B, Ts);
    d.Phi = dz.Ad;
    d.Gamma = dz.Bd;
  }
  d.C = Cy;
  d.Pd_d = sd > 0 ? d.Gamma : MatrixXd::Zero(n, 0);
  {
    // Van Loan: e^{M Ts} with M = [A P 0 0; 0 0 I 0; 0 0 0 I; 0 0 0 0] holds int e^{A(Ts-s)} P s^k/k! ds.
    MatrixXd Mv = MatrixXd::Zero(n + 3 * sw, n + 3 * sw);
    Mv.topLeftCorner(n, n) = A;
    Mv.block(0, n, n, sw) = problem.P;
    Mv.block(n, n + sw, sw, sw).setIdentity();
    Mv.block(n + sw, n + 2 * sw, sw, sw).setIdentity();
    const MatrixXd E = numerics::expm(Mv * Ts);
    d.Pd0 = E.block(0, n, n, sw);
    d.Pd1 = E.block(0, n + sw, n, sw) * S1;
    d.Pd2 = E.block(0, n + 2 * sw, n, sw) * S1 * S1;
  }
  const MatrixXd& K = problem.K;
  MatrixXd PhiL = MatrixXd::Identity(n, n);
  for (int i = 0; i < L; ++i) PhiL = d.Phi * PhiL;
  d.Kx = K * PhiL;
  d.full_predictor = b.predictor == TpfOptions::Predictor::kFull;
  if (d.full_predictor) {
    d.Kb = MatrixXd::Zero(m, L * m);
    MatrixXd PhiPowGamma = d.Gamma;
    for (int j = L - 1; j >= 0; --j) {
      d.Kb.middleCols(j * m, m) = K * PhiPowGamma;
      PhiPowGamma = d.Phi * PhiPowGamma;
    }
  }
  d.H_K = d.Kx.cast<std::complex<double>>() * d.W;
  d.H_C = Cy.cast<std::complex<double>>() * d.W;
  d.H_e = problem.Ce.cast<std::complex<double>>() * d.W + problem.De.cast<std::complex<double>>() * d.H_R;

  // The observer's schedule.
  const int npts = o.max_speed_rad_s > o.min_speed_rad_s ? o.schedule_points : 1;
  MatrixXd G = MatrixXd::Zero(n + s, m + s), Ca = MatrixXd::Zero(p, n + s);
  G.topLeftCorner(n, m) = d.Gamma;
  G.bottomRightCorner(s, s).setIdentity();
  Ca.leftCols(n) = Cy;
  MatrixXd Qn = MatrixXd::Zero(m + s, m + s);
  Qn.diagonal().head(m).setConstant(b.process_noise);
  Qn.diagonal().segment(m, sw).setConstant(b.exosystem_noise);
  if (sd > 0) Qn.diagonal().tail(sd).setConstant(b.disturbance_noise);
  const MatrixXd Rn = MatrixXd::Identity(p, p) * b.sensor_noise;
  auto augmented = [&](double w) {
    MatrixXd Aa = MatrixXd::Zero(n + s, n + s), Ba = MatrixXd::Zero(n + s, m);
    Aa.topLeftCorner(n, n) = A;
    Aa.block(0, n, n, sw) = problem.P;
    Aa.block(n, n, sw, sw) = w * S1;
    if (sd > 0) Aa.block(0, n + sw, n, sd) = B;
    Ba.topRows(n) = B;
    return numerics::c2d_zoh(Aa, Ba, Ts).Ad;
  };
  for (int i = 0; i < npts; ++i) {
    const double w = npts == 1 ? o.min_speed_rad_s
                               : o.min_speed_rad_s + (o.max_speed_rad_s - o.min_speed_rad_s) * i / (npts - 1);
    const MatrixXd Ad = augmented(w);
    MatrixXd M;
    try {
      M = numerics::dkalman(Ad, G, Ca, Qn, Rn).M;
    } catch (const std::runtime_error& e) {
      throw ConfigError("DRE regulator: the observer's Kalman filter at " + fmt(to_rpm(w)) +
                        " rpm: " + e.what());
    }
    d.grid_speed_rad_s.push_back(w);
    d.M_grid.push_back(M);
    MatrixXd Kw0 = MatrixXd::Zero(m, s);
    if (d.full_predictor) {
      MatrixXd AdL = MatrixXd::Identity(n + s, n + s);
      for (int j = 0; j < L; ++j) AdL = Ad * AdL;
      Kw0 = K * AdL.topRightCorner(n, s);
    }
    if (sd > 0) Kw0.rightCols(sd) -= MatrixXd::Identity(m, sd);
    d.Kw0_grid.push_back(Kw0);
  }
  // The scheduled observer's error dynamics at the grid and midway between (the gains interpolated).
  const MatrixXd I = MatrixXd::Identity(n + s, n + s);
  for (std::size_t i = 0; i < d.grid_speed_rad_s.size(); ++i) {
    for (int half = 0; half < (i + 1 < d.grid_speed_rad_s.size() ? 2 : 1); ++half) {
      const double w =
          half == 0 ? d.grid_speed_rad_s[i] : 0.5 * (d.grid_speed_rad_s[i] + d.grid_speed_rad_s[i + 1]);
      const MatrixXd M = half == 0 ? d.M_grid[i] : MatrixXd(0.5 * (d.M_grid[i] + d.M_grid[i + 1]));
      const double rho = (augmented(w) * (I - M * Ca)).eigenvalues().cwiseAbs().maxCoeff();
      r.worst_observer_radius = std::max(r.worst_observer_radius, rho);
      if (!(rho < 1.0)) {
        throw ConfigError("DRE regulator: the scheduled observer is not stable at " + fmt(to_rpm(w)) +
                          " rpm (spectral radius " + fmt(rho) + "); narrow min_speed_rpm .. max_speed_rpm");
      }
    }
  }
  d.method = o.method;
  d.table_step_rad_s = o.table_step_rad_s;
  d.ki = b.integral_gain;
  d.Ts = Ts;
  d.L = L;
  if (b.notch_hz > 0.0) d.notch = notch_biquad(b.notch_hz, b.notch_quality, Ts);
  d.on_step = std::llround(b.on_at_s / Ts);
  d.ramp_steps = std::llround(b.ramp_s / Ts);
  d.target = b.target;
  return r;
}

DreRegulatorResult design_dre_unbalance_regulator(const rotor::RotorModels& models, const MatrixXd& K_axis,
                                                  const DreRegulatorOptions& o) {
  return design_dre_regulator(unbalance_regulator_problem(models, K_axis, o.base), o);
}

DreRegulatorResult design_dre_beam_regulator(const plant::BeamParameters& beam,
                                             const DreRegulatorOptions& o) {
  return design_dre_regulator(beam_regulator_problem(beam, o.base), o);
}

void write_dre_design(const std::string& path, const DreRegulatorResult& r) {
  const DreDesign& d = r.design;
  const DreNormalForm& nf = r.normal_form;
  numerics::MatWriter w(path);
  w.put("Tx", nf.Tx);
  w.put("Gamma_zero", nf.Gamma);
  w.put("Lambda", nf.Lambda);
  w.put("Theta", nf.Theta);
  w.put("Psi", nf.Psi);
  w.put("K_r", r.K_r);
  w.put("F", r.F);
  w.put("desired_poles", r.desired_poles.size() > 0 ? r.desired_poles : MatrixXd::Zero(0, 0));
  w.put("J1", r.kr.J1);
  w.put("J1_start", r.kr.J1_start);
  w.put("iterations", static_cast<double>(r.kr.iterations));
  Eigen::VectorXd rd(static_cast<long>(nf.relative_degree.size()));
  for (std::size_t i = 0; i < nf.relative_degree.size(); ++i)
    rd[static_cast<long>(i)] = nf.relative_degree[i];
  w.put("relative_degree", MatrixXd(rd));
  w.put("anti_stable", static_cast<double>(nf.anti_stable));
  w.put_string("anti_stable_solution", d.bounded.empty() ? "stabilized" : "bounded");
  w.put("Phi", d.Phi);
  w.put("Gamma_u", d.Gamma);
  w.put("C", d.C);
  w.put("Kx", d.Kx);
  w.put("Pd0", d.Pd0);
  w.put("Pd1", d.Pd1);
  w.put("Pd2", d.Pd2);
  Eigen::VectorXd g(static_cast<long>(d.grid_speed_rad_s.size()));
  for (std::size_t i = 0; i < d.grid_speed_rad_s.size(); ++i) g[static_cast<long>(i)] = d.grid_speed_rad_s[i];
  w.put("grid_speed_rad_s", MatrixXd(g));
  w.put("M_design", d.M_grid.front());
  w.put("Ts", d.Ts);
  w.put("L", static_cast<double>(d.L));
  w.put("worst_observer_radius", r.worst_observer_radius);
  w.put_string("method", to_string(d.method));
  w.put_string("target", to_string(d.target));
  w.close();
}

}  // namespace amb::control
