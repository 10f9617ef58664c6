#pragma once
// MATLAB .mat files (MAT 5 format, readable by scipy.io.loadmat and MATLAB) via matio.
//
// Every error (missing file, missing variable, wrong class/shape, non-finite entries) throws
// amb::ConfigError naming the file and the variable, for example
//   "ctrl.mat: variable B has 3x2, expected 4 rows to match A".
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "core/numerics/state_space.hpp"

namespace amb::numerics {

/// Writes variables to a new .mat file (MAT 5, uncompressed; overwrites). Not thread-safe.
/// Cannot create the file -> amb::ConfigError naming the path; a bad or repeated variable name ->
/// std::invalid_argument; put() after close() -> std::logic_error; a failed write -> std::runtime_error.
class MatWriter {
 public:
  explicit MatWriter(const std::string& path);
  ~MatWriter();
  MatWriter(const MatWriter&) = delete;
  MatWriter& operator=(const MatWriter&) = delete;
  MatWriter(MatWriter&&) noexcept;
  MatWriter& operator=(MatWriter&&) noexcept;

  /// Real double matrix (rows x cols, column-major).
  void put(const std::string& name, const Eigen::MatrixXd& value);
  /// Real double 1x1.
  void put(const std::string& name, double value);
  /// 1 x N cell array of char row vectors.
  void put_strings(const std::string& name, const std::vector<std::string>& values);
  /// 1 x N char row vector.
  void put_string(const std::string& name, const std::string& value);
  /// Flushes and closes the file; later put() calls throw. Called by the destructor.
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reads variables from an existing .mat file (MAT 4/5/7.3 as matio supports).
class MatReader {
 public:
  explicit MatReader(const std::string& path);
  ~MatReader();
  MatReader(const MatReader&) = delete;
  MatReader& operator=(const MatReader&) = delete;
  MatReader(MatReader&&) noexcept;
  MatReader& operator=(MatReader&&) noexcept;

  bool has(const std::string& name) const;
  /// Real numeric (any numeric class, converted to double) 2-D matrix; all entries finite.
  Eigen::MatrixXd matrix(const std::string& name) const;
  /// 1x1 real numeric, finite.
  double scalar(const std::string& name) const;
  /// Cell array of char (any shape, read in column-major order) or a single char row vector.
  std::vector<std::string> strings(const std::string& name) const;
  /// Single char row vector.
  std::string string(const std::string& name) const;
  std::vector<std::string> names() const;
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes the variables A, B, C, D, Ts (0 = continuous), input_names, output_names, state_names (names
/// omitted when empty) into an open file, beside any others the caller adds. Does not validate sys.
void put_state_space(MatWriter& w, const StateSpace& sys);
/// A file of put_state_space(sys) alone, after sys.validate().
void save_state_space(const std::string& path, const StateSpace& sys);
/// A, B, C required; D optional (omitted or [] = zeros); Ts optional (omitted or 0 = continuous, must be
/// >= 0); names optional (cell array of char, or a char matrix with one blank-padded name per row). Every
/// dimension is checked against A and the others, e.g. "ctrl.mat: variable B has 3x2, expected 4 rows to
/// match A" (amb::ConfigError naming the file and the variable).
StateSpace load_state_space(const std::string& path);

}  // namespace amb::numerics
