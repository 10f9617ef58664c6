#include "core/numerics/mat_file.hpp"

#include <matio.h>

#include <cctype>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <set>
#include <stdexcept>
#include <utility>

#include "core/util/error.hpp"

namespace amb::numerics {
namespace {

// matio reports details through a process-wide log function that prints to stderr by default.
// Library code must not print, so keep the last message per thread and append it to our errors.
thread_local std::string g_last_matio_message;

void matio_log(int /*log_level*/, char* message) { g_last_matio_message = message ? message : ""; }

void install_matio_log() {
  static std::once_flag once;
  std::call_once(once, [] { Mat_LogInitFunc("amb_numerics", &matio_log); });
}

std::string matio_detail() {
  std::string s = std::exchange(g_last_matio_message, std::string());
  return s.empty() ? std::string() : " (matio: " + s + ")";
}

struct VarDeleter {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using VarPtr = std::unique_ptr<matvar_t, VarDeleter>;

std::string dims_text(const matvar_t* v) {
  std::string s;
  for (int i = 0; i < v->rank; ++i) s += (i ? "x" : "") + std::to_string(v->dims[i]);
  return s;
}

std::string dims_text(const Eigen::MatrixXd& M) {
  return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
}

const char* class_name(matio_classes c) {
  switch (c) {
    case MAT_C_CELL:
      return "cell";
    case MAT_C_STRUCT:
      return "struct";
    case MAT_C_OBJECT:
      return "object";
    case MAT_C_CHAR:
      return "char";
    case MAT_C_SPARSE:
      return "sparse";
    case MAT_C_DOUBLE:
      return "double";
    case MAT_C_SINGLE:
      return "single";
    case MAT_C_INT8:
      return "int8";
    case MAT_C_UINT8:
      return "uint8";
    case MAT_C_INT16:
      return "int16";
    case MAT_C_UINT16:
      return "uint16";
    case MAT_C_INT32:
      return "int32";
    case MAT_C_UINT32:
      return "uint32";
    case MAT_C_INT64:
      return "int64";
    case MAT_C_UINT64:
      return "uint64";
    case MAT_C_FUNCTION:
      return "function";
    default:
      return "unknown";
  }
}

void check_name(const std::string& name) {
  bool ok = !name.empty() && name.size() <= 63 && std::isalpha(static_cast<unsigned char>(name[0]));
  for (char ch : name) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
  if (!ok) {
    throw std::invalid_argument(
        "MatWriter: variable name '" + name +
        "' is not a valid MATLAB name (letter first, then letters, digits, _; <= 63)");
  }
}

template <typename T>
double element(const void* data, std::size_t i) {
  return static_cast<double>(static_cast<const T*>(data)[i]);
}

/// Converts a numeric matio array to double, whatever its stored class.
bool to_doubles(const matvar_t* v, std::size_t count, double* out) {
  double (*get)(const void*, std::size_t) = nullptr;
  switch (v->data_type) {
    case MAT_T_DOUBLE:
      get = &element<double>;
      break;
    case MAT_T_SINGLE:
      get = &element<float>;
      break;
    case MAT_T_INT8:
      get = &element<std::int8_t>;
      break;
    case MAT_T_UINT8:
      get = &element<std::uint8_t>;
      break;
    case MAT_T_INT16:
      get = &element<std::int16_t>;
      break;
    case MAT_T_UINT16:
      get = &element<std::uint16_t>;
      break;
    case MAT_T_INT32:
      get = &element<std::int32_t>;
      break;
    case MAT_T_UINT32:
      get = &element<std::uint32_t>;
      break;
    case MAT_T_INT64:
      get = &element<std::int64_t>;
      break;
    case MAT_T_UINT64:
      get = &element<std::uint64_t>;
      break;
    default:
      return false;
  }
  for (std::size_t i = 0; i < count; ++i) out[i] = get(v->data, i);
  return true;
}

void append_utf8(std::string& s, std::uint32_t cp) {
  if (cp < 0x80) {
    s += static_cast<char>(cp);
  } else if (cp < 0x800) {
    s += static_cast<char>(0xC0 | (cp >> 6));
    s += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    s += static_cast<char>(0xE0 | (cp >> 12));
    s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    s += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

/// Rows of a char array (each row one string, trailing blanks removed as MATLAB pads char matrices).
/// Returns false if the data type is not a character encoding matio gives us.
bool char_rows(const matvar_t* v, std::vector<std::string>& rows_out) {
  if (v->rank != 2) return false;
  const std::size_t rows = v->dims[0], cols = v->dims[1];
  rows_out.assign(rows, std::string());
  if (rows * cols == 0) return true;
  if (v->data == nullptr) return false;
  for (std::size_t r = 0; r < rows; ++r) {
    std::string& s = rows_out[r];
    for (std::size_t c = 0; c < cols; ++c) {
      const std::size_t i = r + c * rows;  // column-major
      switch (v->data_type) {
        case MAT_T_UINT8:
        case MAT_T_INT8:
        case MAT_T_UTF8:
          s += static_cast<const char*>(v->data)[i];
          break;
        case MAT_T_UINT16:
        case MAT_T_INT16:
        case MAT_T_UTF16:
          append_utf8(s, static_cast<const std::uint16_t*>(v->data)[i]);
          break;
        default:
          return false;
      }
    }
    if (rows > 1) {
      while (!s.empty() && s.back() == ' ') s.pop_back();
    }
  }
  return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------- writer

struct MatWriter::Impl {
  std::string path;
  mat_t* mat = nullptr;
  std::set<std::string> names;

  void require_open(const std::string& name) const {
    if (mat == nullptr) throw std::logic_error("MatWriter(" + path + "): put('" + name + "') after close()");
  }
  void claim(const std::string& name) {
    require_open(name);
    check_name(name);
    if (!names.insert(name).second) {
      throw std::invalid_argument("MatWriter(" + path + "): variable " + name + " written twice");
    }
  }
  void write(matvar_t* raw, const std::string& name) {
    VarPtr var(raw);
    if (!var) throw std::runtime_error(path + ": cannot create variable " + name + matio_detail());
    if (Mat_VarWrite(mat, var.get(), MAT_COMPRESSION_NONE) != 0) {
      throw std::runtime_error(path + ": writing variable " + name + " failed" + matio_detail());
    }
  }
};

MatWriter::MatWriter(const std::string& path) : impl_(std::make_unique<Impl>()) {
  install_matio_log();
  impl_->path = path;
  impl_->mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  if (impl_->mat == nullptr) {
    throw ConfigError(path + ": cannot create .mat file" + matio_detail());
  }
}

MatWriter::~MatWriter() {
  if (impl_) close();
}

MatWriter::MatWriter(MatWriter&&) noexcept = default;
MatWriter& MatWriter::operator=(MatWriter&& other) noexcept {
  if (this != &other) {
    if (impl_) close();
    impl_ = std::move(other.impl_);
  }
  return *this;
}

void MatWriter::put(const std::string& name, const Eigen::MatrixXd& value) {
  impl_->claim(name);
  std::size_t dims[2] = {static_cast<std::size_t>(value.rows()), static_cast<std::size_t>(value.cols())};
  // Eigen's default storage is column-major, as MATLAB's; matio only reads the buffer.
  void* data = const_cast<double*>(value.data());
  impl_->write(Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, data, MAT_F_DONT_COPY_DATA),
               name);
}

void MatWriter::put(const std::string& name, double value) {
  impl_->claim(name);
  std::size_t dims[2] = {1, 1};
  impl_->write(Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, &value, MAT_F_DONT_COPY_DATA),
               name);
}

void MatWriter::put_string(const std::string& name, const std::string& value) {
  impl_->claim(name);
  std::size_t dims[2] = {1, value.size()};
  void* data = const_cast<char*>(value.data());
  impl_->write(Mat_VarCreate(name.c_str(), MAT_C_CHAR, MAT_T_UINT8, 2, dims, data, MAT_F_DONT_COPY_DATA),
               name);
}

void MatWriter::put_strings(const std::string& name, const std::vector<std::string>& values) {
  impl_->claim(name);
  std::size_t dims[2] = {1, values.size()};
  VarPtr cell(Mat_VarCreate(name.c_str(), MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0));
  if (!cell) throw std::runtime_error(impl_->path + ": cannot create cell " + name + matio_detail());
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::size_t edims[2] = {1, values[i].size()};
    void* data = const_cast<char*>(values[i].data());
    matvar_t* el = Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT8, 2, edims, data, MAT_F_DONT_COPY_DATA);
    if (el == nullptr) throw std::runtime_error(impl_->path + ": cannot create cell element of " + name);
    Mat_VarSetCell(cell.get(), static_cast<int>(i), el);  // the cell now owns el
  }
  impl_->write(cell.release(), name);
}

void MatWriter::close() {
  if (impl_ && impl_->mat != nullptr) {
    Mat_Close(impl_->mat);
    impl_->mat = nullptr;
  }
}

// ---------------------------------------------------------------------------------------------- reader

struct MatReader::Impl {
  std::string path;
  mat_t* mat = nullptr;
  ~Impl() {
    if (mat != nullptr) Mat_Close(mat);
  }

  ConfigError error(const std::string& name, const std::string& what) const {
    return ConfigError(path + ": variable " + name + " " + what);
  }

  /// Reads a whole variable; throws ConfigError naming it when missing.
  VarPtr read(const std::string& name) const {
    VarPtr v(Mat_VarRead(mat, name.c_str()));
    if (!v) throw ConfigError(path + ": variable " + name + " is missing" + matio_detail());
    return v;
  }
};

MatReader::MatReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  install_matio_log();
  impl_->path = path;
  impl_->mat = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  if (impl_->mat == nullptr) {
    throw ConfigError(path + ": cannot open as a .mat file (missing or not MAT format)" + matio_detail());
  }
}

MatReader::~MatReader() = default;
MatReader::MatReader(MatReader&&) noexcept = default;
MatReader& MatReader::operator=(MatReader&&) noexcept = default;

const std::string& MatReader::path() const { return impl_->path; }

std::vector<std::string> MatReader::names() const {
  std::vector<std::string> out;
  Mat_Rewind(impl_->mat);
  while (matvar_t* raw = Mat_VarReadNextInfo(impl_->mat)) {
    VarPtr v(raw);
    if (v->name != nullptr) out.emplace_back(v->name);
  }
  Mat_Rewind(impl_->mat);
  return out;
}

bool MatReader::has(const std::string& name) const {
  VarPtr v(Mat_VarReadInfo(impl_->mat, name.c_str()));
  g_last_matio_message.clear();
  return v != nullptr;
}

Eigen::MatrixXd MatReader::matrix(const std::string& name) const {
  const VarPtr v = impl_->read(name);
  const bool numeric = v->class_type >= MAT_C_DOUBLE && v->class_type <= MAT_C_UINT64;
  if (!numeric) {
    throw impl_->error(name,
                       std::string("has class ") + class_name(v->class_type) + ", expected a real matrix");
  }
  if (v->isComplex) throw impl_->error(name, "is complex, expected a real matrix");
  if (v->rank != 2) throw impl_->error(name, "has " + dims_text(v.get()) + ", expected a 2-D matrix");
  Eigen::MatrixXd M(static_cast<Eigen::Index>(v->dims[0]), static_cast<Eigen::Index>(v->dims[1]));
  if (M.size() > 0 &&
      (v->data == nullptr || !to_doubles(v.get(), static_cast<std::size_t>(M.size()), M.data()))) {
    throw impl_->error(name, std::string("has unsupported storage for class ") + class_name(v->class_type));
  }
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      if (!std::isfinite(M(i, j))) {
        throw impl_->error(name, "has a non-finite entry at (" + std::to_string(i + 1) + "," +
                                     std::to_string(j + 1) + ") = " + std::to_string(M(i, j)));
      }
    }
  }
  return M;
}

double MatReader::scalar(const std::string& name) const {
  const Eigen::MatrixXd M = matrix(name);
  if (M.rows() != 1 || M.cols() != 1) throw impl_->error(name, "has " + dims_text(M) + ", expected 1x1");
  return M(0, 0);
}

std::string MatReader::string(const std::string& name) const {
  const VarPtr v = impl_->read(name);
  std::vector<std::string> rows;
  if (v->class_type != MAT_C_CHAR || !char_rows(v.get(), rows)) {
    throw impl_->error(name, std::string("has class ") + class_name(v->class_type) + ", expected char");
  }
  if (rows.size() > 1) throw impl_->error(name, "has " + dims_text(v.get()) + ", expected a char row vector");
  return rows.empty() ? std::string() : rows[0];
}

std::vector<std::string> MatReader::strings(const std::string& name) const {
  const VarPtr v = impl_->read(name);
  std::vector<std::string> out;
  if (v->class_type == MAT_C_CHAR) {
    // A char matrix holds one (blank-padded) string per row, as MATLAB's char() and scipy write them.
    if (!char_rows(v.get(), out)) throw impl_->error(name, "has an unsupported char encoding");
    return out;
  }
  if (v->class_type != MAT_C_CELL) {
    throw impl_->error(
        name, std::string("has class ") + class_name(v->class_type) + ", expected a cell array of char");
  }
  std::size_t count = 1;
  for (int i = 0; i < v->rank; ++i) count *= v->dims[i];
  for (std::size_t i = 0; i < count; ++i) {
    matvar_t* el = Mat_VarGetCell(v.get(), static_cast<int>(i));
    std::vector<std::string> rows;
    if (el == nullptr || el->class_type != MAT_C_CHAR || !char_rows(el, rows) || rows.size() > 1) {
      throw impl_->error(name, "element " + std::to_string(i + 1) + " is not a char row vector");
    }
    out.push_back(rows.empty() ? std::string() : rows[0]);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------- models

void put_state_space(MatWriter& w, const StateSpace& sys) {
  w.put("A", sys.A);
  w.put("B", sys.B);
  w.put("C", sys.C);
  w.put("D", sys.D);
  w.put("Ts", sys.Ts);
  if (!sys.input_names.empty()) w.put_strings("input_names", sys.input_names);
  if (!sys.output_names.empty()) w.put_strings("output_names", sys.output_names);
  if (!sys.state_names.empty()) w.put_strings("state_names", sys.state_names);
}

void save_state_space(const std::string& path, const StateSpace& sys) {
  sys.validate();
  MatWriter w(path);
  put_state_space(w, sys);
  w.close();
}

StateSpace load_state_space(const std::string& path) {
  const MatReader r(path);
  auto fail = [&](const std::string& var, const std::string& what) {
    return ConfigError(path + ": variable " + var + " " + what);
  };
  StateSpace sys;
  sys.A = r.matrix("A");
  const long n = sys.A.rows();
  if (sys.A.cols() != n) throw fail("A", "has " + dims_text(sys.A) + ", expected a square matrix");
  sys.B = r.matrix("B");
  if (sys.B.rows() != n) {
    throw fail("B", "has " + dims_text(sys.B) + ", expected " + std::to_string(n) + " rows to match A");
  }
  sys.C = r.matrix("C");
  if (sys.C.cols() != n) {
    throw fail("C", "has " + dims_text(sys.C) + ", expected " + std::to_string(n) + " columns to match A");
  }
  const long m = sys.B.cols(), p = sys.C.rows();
  if (r.has("D")) {
    sys.D = r.matrix("D");
    if (sys.D.size() == 0 && m * p != 0) sys.D = Eigen::MatrixXd::Zero(p, m);
  } else {
    sys.D = Eigen::MatrixXd::Zero(p, m);
  }
  if (sys.D.rows() != p || sys.D.cols() != m) {
    throw fail("D", "has " + dims_text(sys.D) + ", expected " + std::to_string(p) + "x" + std::to_string(m) +
                        " to match C rows and B columns");
  }
  if (r.has("Ts")) {
    sys.Ts = r.scalar("Ts");
    if (sys.Ts < 0.0) throw fail("Ts", "= " + std::to_string(sys.Ts) + ": must be >= 0 (0 = continuous)");
  }
  auto names = [&](const char* var, std::vector<std::string>& out, long expected) {
    if (!r.has(var)) return;
    out = r.strings(var);
    if (static_cast<long>(out.size()) != expected) {
      throw fail(var, "has " + std::to_string(out.size()) + " entries, expected " + std::to_string(expected));
    }
  };
  names("input_names", sys.input_names, m);
  names("output_names", sys.output_names, p);
  names("state_names", sys.state_names, n);
  return sys;
}

}  // namespace amb::numerics
