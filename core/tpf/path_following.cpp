#include "core/tpf/path_following.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/config/toml_reader.hpp"
#include "core/numerics/balancing.hpp"
#include "core/numerics/mat_file.hpp"
#include "core/numerics/state_space.hpp"
#include "core/tpf/tpf_conditions.hpp"
#include "core/util/error.hpp"

namespace amb::tpf {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using Clock = std::chrono::steady_clock;

std::string number(double v) { return config::format_number(v); }

void check_model(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B) {
  const auto dims = [](const Eigen::Ref<const MatrixXd>& M) {
    return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
  };
  if (A.rows() == 0 || A.rows() != A.cols()) {
    throw ConfigError("tpf design model: A is " + dims(A) + ", must be square and non-empty");
  }
  if (B.rows() != A.rows() || B.cols() == 0) {
    throw ConfigError("tpf design model: B is " + dims(B) + ", expected " + std::to_string(A.rows()) +
                      " rows and at least one column to match A (" + dims(A) + ")");
  }
  for (const auto& [name, M] :
       {std::pair<const char*, const Eigen::Ref<const MatrixXd>*>{"A", &A}, {"B", &B}}) {
    for (Eigen::Index j = 0; j < M->cols(); ++j) {
      for (Eigen::Index i = 0; i < M->rows(); ++i) {
        if (!std::isfinite((*M)(i, j))) {
          throw ConfigError(std::string("tpf design model: ") + name + "(" + std::to_string(i) + ", " +
                            std::to_string(j) + ") = " + number((*M)(i, j)) + ": must be finite");
        }
      }
    }
  }
  if (B.norm() == 0.0) throw ConfigError("tpf design model: B is zero: the model has no input");
}

MatrixXd identity(Eigen::Index n) { return MatrixXd::Identity(n, n); }

double min_eigenvalue(const MatrixXd& S) {
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(0.5 * (S + S.transpose()), Eigen::EigenvaluesOnly)
      .eigenvalues()(0);
}

const char* objective_name(int k) {
  switch (k) {
    case 0:
      return "delay";
    case 1:
      return "omega";
    default:
      return "alpha";
  }
}

struct Point {
  MatrixXd W;
  double alpha, omega, D;
};

struct StepOutcome {
  SdpStatus status;
  Point point;
};

// One linearised problem (5.1a)-(5.1g) with objective (5.2) number k, in the coordinates where W0 = I.
StepOutcome solve_linearised_step(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                                  const Point& p0, double h, int k, const TpfOptions& options) {
  const Eigen::Index n = A.rows();
  // Coordinates x = L z with W0 = L L' (Cholesky): W0 becomes I.
  const Eigen::LLT<MatrixXd> llt(p0.W);
  const MatrixXd L = llt.matrixL();
  const MatrixXd At = llt.matrixL().solve(A * L);
  const MatrixXd Bt = llt.matrixL().solve(B);
  const MatrixXd I = identity(n);
  const MatrixXd& Wt = I;
  const MatrixXd BBt = Bt * Bt.transpose();
  const MatrixXd AW = At + At.transpose();
  const DelayTermLinearisation lin = linearise_tpf_delay_term(p0.alpha, p0.omega, p0.D);

  // Margin of a strict LMI whose value at the zero step is C: relative to C, but at most half of C's
  // own smallest eigenvalue, so that the zero step stays feasible.
  const auto margin_for = [&](const MatrixXd& C) {
    return std::max(0.0, std::min(options.lmi_margin * C.norm(), 0.5 * min_eigenvalue(C)));
  };

  LmiProblem problem;
  const SymmetricVar Y = problem.add_symmetric(static_cast<int>(n));  // dW in scaled coordinates
  const ScalarVar a = problem.add_scalar();                           // d_alpha / alpha0
  const ScalarVar w = problem.add_scalar();                           // d_omega / omega0
  const ScalarVar d = problem.add_scalar();                           // dD / D0

  // (5.1a): alpha0 W0 - B B' + alpha0 dW + W0 d_alpha >= 0.
  const MatrixXd Ca = p0.alpha * Wt - BBt;
  SymmetricAffine lmi_a(static_cast<int>(n), "(5.1a)");
  lmi_a.add_constant(Ca).add_matrix(Y, p0.alpha).add_scalar(a, p0.alpha * Wt);
  problem.add_lmi(lmi_a, margin_for(Ca));

  // (5.1b), negated: omega0 W0 - A W0 - W0 A' + omega0 dW - A dW - dW A' + W0 d_omega > 0.
  const MatrixXd Cb = p0.omega * Wt - AW;
  SymmetricAffine lmi_b(static_cast<int>(n), "(5.1b)");
  lmi_b.add_constant(Cb).add_matrix(Y, p0.omega).add_congruence(Y, -At, I).add_scalar(w, p0.omega * Wt);
  problem.add_lmi(lmi_b, margin_for(Cb));

  // (5.1c), negated: B B' - A W0 - W0 A' - f0 W0 - A dW - dW A' - f0 dW
  //                  - W0 (f_alpha d_alpha + f_omega d_omega + f_D dD) > 0.
  const MatrixXd Cc = BBt - AW - lin.f * Wt;
  SymmetricAffine lmi_c(static_cast<int>(n), "(5.1c)");
  lmi_c.add_constant(Cc)
      .add_congruence(Y, -At, I)
      .add_matrix(Y, -lin.f)
      .add_scalar(a, -lin.df_dalpha * p0.alpha * Wt)
      .add_scalar(w, -lin.df_domega * p0.omega * Wt)
      .add_scalar(d, -lin.df_ddelay * p0.D * Wt);
  problem.add_lmi(lmi_c, margin_for(Cc));

  // (5.1d): [h W0, dW; dW, h W0] >= 0.
  MatrixXd top(2 * n, n), bottom(2 * n, n);
  top << I, MatrixXd::Zero(n, n);
  bottom << MatrixXd::Zero(n, n), I;
  MatrixXd Cd = MatrixXd::Zero(2 * n, 2 * n);
  Cd.topLeftCorner(n, n) = h * Wt;
  Cd.bottomRightCorner(n, n) = h * Wt;
  SymmetricAffine lmi_d(static_cast<int>(2 * n), "(5.1d)");
  lmi_d.add_constant(Cd).add_congruence(Y, top, bottom);
  problem.add_lmi(lmi_d);

  // (5.1e)-(5.1g): [h x0, dx; dx, h x0] >= 0, divided by x0 > 0.
  const MatrixXd Ch = h * identity(2);
  MatrixXd off(2, 2);
  off << 0.0, 1.0, 1.0, 0.0;
  const std::pair<ScalarVar, const char*> bounds[] = {{d, "(5.1e)"}, {a, "(5.1f)"}, {w, "(5.1g)"}};
  for (const auto& [x, name] : bounds) {
    SymmetricAffine lmi(2, name);
    lmi.add_constant(Ch).add_scalar(x, off);
    problem.add_lmi(lmi);
  }
  if (options.monotone_delay) {
    SymmetricAffine lmi(1, "dD >= 0");
    lmi.add_scalar(d, identity(1));
    problem.add_lmi(lmi);
  }

  // (5.2).
  if (k == 0) problem.set_objective(d, -1.0);
  if (k == 1) problem.set_objective(w, 1.0);
  if (k == 2) problem.set_objective(a, 1.0);

  const SdpResult r = problem.solve(options.sdp);
  StepOutcome out{r.status, p0};
  if (r.status == SdpStatus::kOptimal || r.status == SdpStatus::kFeasible) {
    const MatrixXd Wn = L * (Wt + r.value(Y)) * L.transpose();
    out.point.W = 0.5 * (Wn + Wn.transpose());
    out.point.alpha = p0.alpha * (1.0 + r.value(a));
    out.point.omega = p0.omega * (1.0 + r.value(w));
    out.point.D = p0.D * (1.0 + r.value(d));
  }
  return out;
}

}  // namespace

void TpfOptions::validate() const {
  const auto positive = [](const char* name, double v) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw ConfigError(std::string("tpf.") + name + " = " + number(v) + ": must be > 0");
  };
  positive("alpha0", alpha0);
  positive("omega0", omega0);
  positive("delay0_s", delay0_s);
  if (!(h_step0 > 0.0 && h_step0 < 1.0)) {
    throw ConfigError("tpf.h_step0 = " + number(h_step0) + ": must be in (0, 1)");
  }
  if (!(h_step_min > 0.0 && h_step_min <= h_step0)) {
    throw ConfigError("tpf.h_step_min = " + number(h_step_min) +
                      ": must be in (0, h_step0 = " + number(h_step0) + "]");
  }
  if (!(h_step_growth >= 1.0) || !std::isfinite(h_step_growth)) {
    throw ConfigError("tpf.h_step_growth = " + number(h_step_growth) + ": must be >= 1");
  }
  if (max_iterations < 0) {
    throw ConfigError("tpf.max_iterations = " + std::to_string(max_iterations) + ": must be >= 0");
  }
  if (stall_iterations < 1) {
    throw ConfigError("tpf.stall_iterations = " + std::to_string(stall_iterations) + ": must be >= 1");
  }
  if (!(stall_tolerance >= 0.0) || !std::isfinite(stall_tolerance)) {
    throw ConfigError("tpf.stall_tolerance = " + number(stall_tolerance) + ": must be >= 0");
  }
  if (!(lmi_margin >= 0.0 && lmi_margin < 1.0)) {
    throw ConfigError("tpf.lmi_margin = " + number(lmi_margin) + ": must be in [0, 1)");
  }
}

const char* to_string(TpfStart start) { return start == TpfStart::kShift ? "shift" : "margin"; }

MatrixXd find_initial_tpf_w(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                            double alpha, double omega, double delay_s, TpfStart method,
                            const SdpOptions& sdp) {
  check_model(A, B);
  const Eigen::Index n = A.rows();
  const std::string where = "tpf initial point alpha0 = " + number(alpha) + ", omega0 = " + number(omega) +
                            ", D0 = " + number(delay_s) + " s";
  // (4.9b) asks for a Lyapunov matrix of A - omega/2 I: impossible if A has a pole at or right of omega/2.
  const double abscissa = numerics::spectral_abscissa(A);
  const double t_max = omega - 2.0 * abscissa;
  if (!(t_max > 0.0)) {
    throw ConfigError(where + ": no W satisfies (4.9): the model has a pole with real part " +
                      number(abscissa) + " >= omega0 / 2 (4.9b)");
  }
  // Balanced coordinates x = T z with a unit-norm input matrix; W = beta^2 T Wz T'.
  const VectorXd t = numerics::balance_matrix(A).scale;
  const MatrixXd Az = t.cwiseInverse().asDiagonal() * A * t.asDiagonal();
  MatrixXd Bz = t.cwiseInverse().asDiagonal() * B;
  const double beta = Bz.norm();
  Bz /= beta;
  const MatrixXd BBt = Bz * Bz.transpose();
  const MatrixXd I = identity(n);
  const double f = tpf_delay_term(alpha, omega, delay_s);

  // (4.9a) - (4.9c) in W with W <= I (fixing the scale that the homogeneous (4.9b), (4.9c) leave free).
  // kShift: (4.9b) with omega - shift and (4.9c) with 2c + shift, i.e. the margins
  //   omega W - A W - W A' >= shift W,   B B' - (A + cI) W - W (A + cI)' >= shift W,
  // independent of the coordinates; kMargin: the same with "margin I" on the right, margin a variable.
  const auto solve = [&](double shift, bool margin_variable) -> std::optional<MatrixXd> {
    LmiProblem problem;
    const SymmetricVar W = problem.add_symmetric(static_cast<int>(n));
    SymmetricAffine a(static_cast<int>(n), "(4.9a)");
    a.add_constant(-BBt).add_matrix(W, alpha);
    problem.add_lmi(a);
    SymmetricAffine b(static_cast<int>(n), "(4.9b)");
    b.add_matrix(W, omega - shift).add_congruence(W, -Az, I);
    SymmetricAffine c(static_cast<int>(n), "(4.9c)");
    c.add_constant(BBt).add_congruence(W, -Az, I).add_matrix(W, -(f + shift));
    if (margin_variable) {
      const ScalarVar margin = problem.add_scalar();
      b.add_scalar(margin, -I);
      c.add_scalar(margin, -I);
      problem.set_objective(margin, -1.0);
    }
    problem.add_lmi(b);
    problem.add_lmi(c);
    SymmetricAffine bound(static_cast<int>(n), "W <= I");
    bound.add_constant(I).add_matrix(W, -1.0);
    problem.add_lmi(bound);
    const SdpResult r = problem.solve(sdp);
    if (r.status != SdpStatus::kOptimal) return std::nullopt;
    MatrixXd Wx = beta * beta * t.asDiagonal() * r.value(W) * t.asDiagonal();
    Wx = 0.5 * (Wx + Wx.transpose());
    if (!verify_tpf_conditions(A, B, Wx, alpha, omega, delay_s)) return std::nullopt;
    return Wx;
  };

  std::optional<MatrixXd> best;
  if (method == TpfStart::kMargin) {
    best = solve(0.0, true);
  } else {
    // Quasi-convex in the shift: bisection over SDP feasibility problems.
    double lo = 0.0, hi = t_max;
    for (int k = 0; k < 14; ++k) {
      const double mid = 0.5 * (lo + hi);
      if (auto W = solve(mid, false)) {
        best = std::move(W);
        lo = mid;
      } else {
        hi = mid;
      }
    }
  }
  if (!best) {
    throw ConfigError(where + ": no W satisfies (4.9) by start method '" + to_string(method) +
                      "' (the SDP in W is infeasible or its W fails the eigenvalue check); the model may be "
                      "uncontrollable, badly scaled, or alpha0 too small");
  }
  return *best;
}

namespace {

// One path-following run from `p`. `run` of `runs` scales the progress fraction.
TpfDesign follow_path(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B, Point p,
                      TpfStart start_method, const TpfOptions& options, const TpfProgressCallback& progress,
                      int run, int runs, const std::function<double()>& elapsed) {
  double margin = 0.0;
  verify_tpf_conditions(A, B, p.W, p.alpha, p.omega, p.D, &margin);

  TpfDesign design;
  design.A = A;
  design.B = B;
  design.alpha0 = options.alpha0;
  design.omega0 = options.omega0;
  design.delay0_s = options.delay0_s;
  design.start = to_string(start_method);
  std::vector<Eigen::Vector3d> path;
  std::vector<double> delay_history{p.D};  // Dbar after each iteration (index 0: start)
  double h = options.h_step0;
  design.stop_reason = "iteration limit (" + std::to_string(options.max_iterations) + ")";

  for (int it = 1; it <= options.max_iterations; ++it) {
    const int k = static_cast<int>(path.size() % 3);
    const StepOutcome step = solve_linearised_step(A, B, p, h, k, options);
    bool accepted = false;
    if (step.status == SdpStatus::kOptimal || step.status == SdpStatus::kFeasible) {
      double m = 0.0;
      if (verify_tpf_conditions(A, B, step.point.W, step.point.alpha, step.point.omega, step.point.D, &m) &&
          (!options.monotone_delay || step.point.D >= p.D)) {
        p = step.point;
        margin = m;
        accepted = true;
        path.emplace_back(p.D, p.alpha, p.omega);
      }
    }
    h = accepted ? std::min(options.h_step0, h * options.h_step_growth) : 0.5 * h;
    delay_history.push_back(p.D);
    design.iterations = it;

    const double t = elapsed();
    TpfProgress report;
    report.iteration = it;
    report.start = design.start;
    report.accepted = accepted;
    report.objective = objective_name(k);
    report.sdp_status = to_string(step.status);
    report.delay_s = p.D;
    report.alpha = p.alpha;
    report.omega = p.omega;
    report.h_step = h;
    report.margin = margin;
    const double by_iterations = static_cast<double>(it) / std::max(1, options.max_iterations);
    const double by_step = std::log(options.h_step0 / h) / std::log(options.h_step0 / options.h_step_min);
    const double in_run = std::clamp(std::max(by_iterations, by_step), 0.0, 1.0);
    report.fraction = (run + in_run) / runs;
    report.elapsed_s = t;
    report.eta_s = report.fraction > 0.0 ? t * (1.0 - report.fraction) / report.fraction : 0.0;
    if (progress) progress(report);

    if (h < options.h_step_min) {
      design.stop_reason = "h_step " + number(h) + " below the floor " + number(options.h_step_min);
      break;
    }
    if (it >= options.stall_iterations) {
      const double before =
          delay_history[delay_history.size() - 1 - static_cast<std::size_t>(options.stall_iterations)];
      if (p.D <= before * (1.0 + options.stall_tolerance)) {
        design.stop_reason = "no improvement of Dbar by more than " + number(options.stall_tolerance) +
                             " over " + std::to_string(options.stall_iterations) + " iterations";
        break;
      }
    }
  }

  design.W = p.W;
  design.K = tpf_gain(B, p.W);
  design.alpha = p.alpha;
  design.omega = p.omega;
  design.delay_s = p.D;
  design.accepted = static_cast<int>(path.size());
  design.path.resize(static_cast<Eigen::Index>(path.size()), 3);
  for (std::size_t i = 0; i < path.size(); ++i) {
    design.path.row(static_cast<Eigen::Index>(i)) = path[i].transpose();
  }
  design.h_step = h;
  if (!verify_tpf_conditions(A, B, design.W, design.alpha, design.omega, design.delay_s, &design.margin)) {
    // Every accepted point passed this check; reaching here is a programming error.
    throw std::logic_error("design_tpf_path_following: the final point fails (4.9)");
  }
  return design;
}

}  // namespace

TpfDesign design_tpf_path_following(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                                    const TpfOptions& options, const TpfProgressCallback& progress) {
  options.validate();
  check_model(A, B);
  const auto clock_start = Clock::now();
  const std::function<double()> elapsed = [&] {
    return std::chrono::duration<double>(Clock::now() - clock_start).count();
  };

  std::vector<TpfStart> starts{TpfStart::kShift};
  if (options.try_both_starts) starts.push_back(TpfStart::kMargin);
  std::optional<TpfDesign> best;
  std::string failures;
  int total_iterations = 0;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    std::optional<MatrixXd> W;
    try {
      W = find_initial_tpf_w(A, B, options.alpha0, options.omega0, options.delay0_s, starts[i], options.sdp);
    } catch (const ConfigError& e) {
      failures += std::string(failures.empty() ? "" : "; ") + e.what();
      continue;
    }
    TpfDesign d =
        follow_path(A, B, Point{*W, options.alpha0, options.omega0, options.delay0_s}, starts[i], options,
                    progress, static_cast<int>(i), static_cast<int>(starts.size()), elapsed);
    total_iterations += d.iterations;
    if (!best || d.delay_s > best->delay_s) best = std::move(d);
  }
  if (!best) throw ConfigError(failures);
  best->skipped_starts = failures;
  best->total_iterations = total_iterations;
  best->wall_time_s = elapsed();
  return *best;
}

void write_tpf_design(const std::string& path, const TpfDesign& design) {
  numerics::MatWriter out(path);
  out.put("W", design.W);
  out.put("K", design.K);
  out.put("alpha", design.alpha);
  out.put("omega", design.omega);
  out.put("Dbar", design.delay_s);
  out.put("A", design.A);
  out.put("B", design.B);
  out.put("path", design.path);
  Eigen::MatrixXd start(1, 3);
  start << design.delay0_s, design.alpha0, design.omega0;
  out.put("start", start);
  out.put("iterations", static_cast<double>(design.iterations));
  out.put("accepted", static_cast<double>(design.accepted));
  out.put("h_step", design.h_step);
  out.put("margin", design.margin);
  out.close();
}

}  // namespace amb::tpf
