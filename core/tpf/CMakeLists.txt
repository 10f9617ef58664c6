# SDPA 7.3 is a static C++ library; it factorises its Schur complement with sequential MUMPS and needs
# BLAS/LAPACK and the Fortran runtime behind it.
find_library(DMUMPS_SEQ_LIB dmumps_seq REQUIRED)
find_library(MUMPS_COMMON_SEQ_LIB mumps_common_seq REQUIRED)
find_library(PORD_SEQ_LIB pord_seq REQUIRED)
find_library(MPISEQ_LIB mpiseq_seq REQUIRED)
add_library(amb_sdpa INTERFACE)
target_link_libraries(amb_sdpa INTERFACE ${SDPA_LIB} ${DMUMPS_SEQ_LIB} ${MUMPS_COMMON_SEQ_LIB} ${PORD_SEQ_LIB}
                      ${MPISEQ_LIB} LAPACK::LAPACK BLAS::BLAS gfortran Threads::Threads)

amb_add_library(amb_tpf DEPS amb_numerics amb_config amb_util amb_sdpa)
