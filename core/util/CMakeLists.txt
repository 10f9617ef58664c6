amb_add_library(amb_util DEPS Eigen3::Eigen spdlog::spdlog)
