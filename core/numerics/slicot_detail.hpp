#pragma once
// Internal to amb_numerics: Fortran prototypes of the SLICOT and LAPACK routines used here (the only place
// in the tree that declares them), and the shared argument checks. Not for use outside core/numerics/*.cpp:
// other rooms call the wrappers (riccati.hpp, hinf.hpp, balancing.hpp, frequency_response.hpp, ...).
//
// Calling convention (gfortran >= 8): every argument by reference, integers as int (LP64 build of
// libslicot), LOGICAL as int, and one trailing size_t per CHARACTER argument with its length.
#include <Eigen/Dense>
#include <complex>
#include <cstddef>
#include <string>

extern "C" {

// Riccati: SB02OD (continuous and discrete, generalized Schur method).
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo, const char* jobl,
             const char* sort, const int* n, const int* m, const int* p, const double* a, const int* lda,
             const double* b, const int* ldb, const double* q, const int* ldq, const double* r,
             const int* ldr, const double* l, const int* ldl, double* rcond, double* x, const int* ldx,
             double* alfar, double* alfai, double* beta, double* s, const int* lds, double* t, const int* ldt,
             double* u, const int* ldu, const double* tol, int* iwork, double* dwork, const int* ldwork,
             int* bwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t, std::size_t,
             std::size_t);

// Lyapunov: SB03MD.
void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const int* n, double* a,
             const int* lda, double* u, const int* ldu, double* c, const int* ldc, double* scale, double* sep,
             double* ferr, double* wr, double* wi, int* iwork, double* dwork, const int* ldwork, int* info,
             std::size_t, std::size_t, std::size_t, std::size_t);

// Sylvester: SB04MD (A X + X B = C) and SB04QD (X + A X B = C).
void sb04md_(const int* n, const int* m, double* a, const int* lda, double* b, const int* ldb, double* c,
             const int* ldc, double* z, const int* ldz, int* iwork, double* dwork, const int* ldwork,
             int* info);
void sb04qd_(const int* n, const int* m, double* a, const int* lda, double* b, const int* ldb, double* c,
             const int* ldc, double* z, const int* ldz, int* iwork, double* dwork, const int* ldwork,
             int* info);

// Hankel norm / singular values: AB13AD (function).
double ab13ad_(const char* dico, const char* equil, const int* n, const int* m, const int* p,
               const double* alpha, double* a, const int* lda, double* b, const int* ldb, double* c,
               const int* ldc, int* ns, double* hsv, double* dwork, const int* ldwork, int* info, std::size_t,
               std::size_t);

// Balanced truncation: AB09AD.
void ab09ad_(const char* dico, const char* job, const char* equil, const char* ordsel, const int* n,
             const int* m, const int* p, int* nr, double* a, const int* lda, double* b, const int* ldb,
             double* c, const int* ldc, double* hsv, const double* tol, int* iwork, double* dwork,
             const int* ldwork, int* iwarn, int* info, std::size_t, std::size_t, std::size_t, std::size_t);

// Reduction of unstable systems (the unstable part kept, the stable part reduced): AB09ND.
void ab09nd_(const char* dico, const char* job, const char* equil, const char* ordsel, const int* n,
             const int* m, const int* p, int* nr, const double* alpha, double* a, const int* lda, double* b,
             const int* ldb, double* c, const int* ldc, double* d, const int* ldd, int* ns, double* hsv,
             const double* tol1, const double* tol2, int* iwork, double* dwork, const int* ldwork, int* iwarn,
             int* info, std::size_t, std::size_t, std::size_t, std::size_t);

// H-infinity synthesis: SB10FD (continuous), SB10DD (discrete).
void sb10fd_(const int* n, const int* m, const int* np, const int* ncon, const int* nmeas,
             const double* gamma, const double* a, const int* lda, const double* b, const int* ldb,
             const double* c, const int* ldc, const double* d, const int* ldd, double* ak, const int* ldak,
             double* bk, const int* ldbk, double* ck, const int* ldck, double* dk, const int* lddk,
             double* rcond, const double* tol, int* iwork, double* dwork, const int* ldwork, int* bwork,
             int* info);
void sb10dd_(const int* n, const int* m, const int* np, const int* ncon, const int* nmeas,
             const double* gamma, const double* a, const int* lda, const double* b, const int* ldb,
             const double* c, const int* ldc, const double* d, const int* ldd, double* ak, const int* ldak,
             double* bk, const int* ldbk, double* ck, const int* ldck, double* dk, const int* lddk, double* x,
             const int* ldx, double* z, const int* ldz, double* rcond, const double* tol, int* iwork,
             double* dwork, const int* ldwork, int* bwork, int* info);

// L-infinity norm: AB13DD.
void ab13dd_(const char* dico, const char* jobe, const char* equil, const char* jobd, const int* n,
             const int* m, const int* p, double* fpeak, double* a, const int* lda, double* e, const int* lde,
             double* b, const int* ldb, double* c, const int* ldc, double* d, const int* ldd, double* gpeak,
             const double* tol, int* iwork, double* dwork, const int* ldwork, std::complex<double>* cwork,
             const int* lcwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t);

// State-space balancing: TB01ID ([A B; C 0] scaled by a diagonal state similarity).
void tb01id_(const char* job, const int* n, const int* m, const int* p, double* maxred, double* a,
             const int* lda, double* b, const int* ldb, double* c, const int* ldc, double* scale, int* info,
             std::size_t);

// LAPACK DGEBAL: permutation and / or diagonal scaling of a general matrix (JOB = 'S': scaling only).
void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi, double* scale,
             int* info, std::size_t);

// Additive spectral decomposition (A block-diagonalised, the leading block's eigenvalues in a domain): TB01KD.
void tb01kd_(const char* dico, const char* stdom, const char* joba, const int* n, const int* m, const int* p,
             const double* alpha, double* a, const int* lda, double* b, const int* ldb, double* c,
             const int* ldc, int* ndim, double* u, const int* ldu, double* wr, double* wi, double* dwork,
             const int* ldwork, int* info, std::size_t, std::size_t, std::size_t);

// LAPACK ZGEES: complex Schur factorisation A = Q T Q^H.
void zgees_(const char* jobvs, const char* sort, void* select, const int* n, std::complex<double>* a,
            const int* lda, int* sdim, std::complex<double>* w, std::complex<double>* vs, const int* ldvs,
            std::complex<double>* work, const int* lwork, double* rwork, int* bwork, int* info, std::size_t,
            std::size_t);

}  // extern "C"

namespace amb::numerics::detail {

/// "3x2"
std::string shape(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// Throws std::invalid_argument "<fn>: <name> is RxC, expected square" unless M is square.
void require_square(const char* fn, const char* name, const Eigen::Ref<const Eigen::MatrixXd>& M);
/// Throws std::invalid_argument unless M is rows x cols (a negative value means "any").
void require_shape(const char* fn, const char* name, const Eigen::Ref<const Eigen::MatrixXd>& M, long rows,
                   long cols, const char* why);
/// Throws std::invalid_argument naming the matrix unless every entry is finite.
void require_finite(const char* fn, const char* name, const Eigen::Ref<const Eigen::MatrixXd>& M);
/// Throws std::runtime_error "<fn>: SLICOT <routine> failed with INFO = <info> (<meaning>)".
[[noreturn]] void throw_slicot(const char* fn, const char* routine, int info, const std::string& meaning);

/// LDA-style leading dimension: max(1, n).
inline int ld(long n) { return n > 1 ? static_cast<int>(n) : 1; }

}  // namespace amb::numerics::detail
