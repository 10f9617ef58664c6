amb_add_library(amb_link DEPS amb_util amb_config)
