amb_add_library(amb_plant DEPS amb_util amb_config amb_rig Eigen3::Eigen)
