# Hardware backends behind plant::PlantBackend: a board over UDP (zlib's crc32 on every frame) and a DAQ
# card through comedilib; the board emulator amb-io-sim serves the simulated plants of core/backend.
amb_add_library(amb_hardware DEPS amb_backend amb_experiment ZLIB::ZLIB PkgConfig::COMEDI spdlog::spdlog)
