amb_add_library(amb_dds DEPS amb_util amb_idl CLI11::CLI11 spdlog::spdlog)
