amb_add_library(amb_numerics DEPS amb_util Eigen3::Eigen amb_slicot amb_matio)
