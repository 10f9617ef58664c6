amb_add_library(amb_dds DEPS amb_util amb_idl amb_link amb_plant amb_experiment CLI11::CLI11 spdlog::spdlog OpenSSL::Crypto)
