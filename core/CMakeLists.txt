# The shared library folder: one static library per subfolder, each globbing its own .cpp files.
# Dependencies point downwards only, and each process links only the rooms it uses (docs/architecture.md):
#   util <- config <- rig (rig files, pure parsing) <- experiment (the experiment as plain data) ;
#   numerics ; plant (interfaces, beam ODE) <- rotor (FE model) <- backend (CVODE, simulated plants) ;
#   control (run-time controllers) <- design (rig-specific design, loop analysis, the controller factory);
#   tpf (the LMI synthesis of the TPF gain) ;
#   backend <- hardware (UDP board, Comedi card, the board emulator) ;
#   link (cable, lockstep resolution) ; monitor (log, metrics, run folder) ; dds (participants, conversions).
add_subdirectory(util)
add_subdirectory(numerics)
add_subdirectory(config)
add_subdirectory(rig)
add_subdirectory(link)
add_subdirectory(experiment)
add_subdirectory(plant)
add_subdirectory(rotor)
add_subdirectory(backend)
add_subdirectory(hardware)
add_subdirectory(control)
add_subdirectory(tpf)
add_subdirectory(design)
add_subdirectory(safety)
add_subdirectory(monitor)
add_subdirectory(dds)
