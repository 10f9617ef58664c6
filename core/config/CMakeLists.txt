amb_add_library(amb_config DEPS amb_util tomlplusplus::tomlplusplus)
