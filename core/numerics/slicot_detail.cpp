#include "core/numerics/slicot_detail.hpp"

#include <stdexcept>

namespace amb::numerics::detail {

std::string shape(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
}

void require_square(const char* fn, const char* name, const Eigen::Ref<const Eigen::MatrixXd>& M) {
  if (M.rows() != M.cols()) {
    throw std::invalid_argument(std::string(fn) + ": " + name + " is " + shape(M) + ", expected square");
  }
}

void require_shape(const char* fn, const char* name, const Eigen::Ref<const Eigen::MatrixXd>& M, long rows,
                   long cols, const char* why) {
  if ((rows >= 0 && M.rows() != rows) || (cols >= 0 && M.cols() != cols)) {
    const std::string r = rows >= 0 ? std::to_string(rows) : std::string("*");
    const std::string c = cols >= 0 ? std::to_string(cols) : std::string("*");
    throw std::invalid_argument(std::string(fn) + ": " + name + " is " + shape(M) + ", expected " + r + "x" +
                                c + " " + why);
  }
}

void require_finite(const char* fn, const char* name, const Eigen::Ref<const Eigen::MatrixXd>& M) {
  if (!M.allFinite()) {
    throw std::invalid_argument(std::string(fn) + ": " + name + " has non-finite entries");
  }
}

void throw_slicot(const char* fn, const char* routine, int info, const std::string& meaning) {
  throw std::runtime_error(std::string(fn) + ": SLICOT " + routine + " failed with INFO = " +
                           std::to_string(info) + (meaning.empty() ? "" : " (" + meaning + ")"));
}

}  // namespace amb::numerics::detail
