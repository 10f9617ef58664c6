# Optimal H-infinity gamma of the AMB-axis plant in tests/numerics/hinf_test.cpp by the DGKF conditions,
# independent of SLICOT. Run: /usr/bin/python3 tests/numerics/golden/hinf_gamma_opt.py  (prints 1.057103980623511)
import numpy as np, scipy.linalg as sl
def ric(H):
    n=H.shape[0]//2
    T,Z,sdim=sl.schur(H,sort='lhp')
    if sdim!=n: return None
    X=Z[n:,:n]@np.linalg.inv(Z[:n,:n]); X=(X+X.T)/2
    return X
def ok(A,B1,B2,C1,C2,r12,r21,g):
    H=np.block([[A, B1@B1.T/g**2 - B2@B2.T/r12],[-C1.T@C1, -A.T]])
    J=np.block([[A.T, C1.T@C1/g**2 - C2.T@C2/r21],[-B1@B1.T, -A]])
    if np.min(np.abs(np.linalg.eigvals(H).real))<1e-9 or np.min(np.abs(np.linalg.eigvals(J).real))<1e-9: return False
    X=ric(H); Y=ric(J)
    if X is None or Y is None: return False
    if np.linalg.eigvalsh(X).min()< -1e-9 or np.linalg.eigvalsh(Y).min()< -1e-9: return False
    return max(abs(np.linalg.eigvals(X@Y)))<g**2
A=np.array([[0,1],[25,0.]]); B1=np.array([[0,0],[1,0.]]); B2=np.array([[0],[1.]])
C1=np.array([[1,0],[0,0.]]); C2=np.array([[1,0.]])
lo,hi=1e-3,1e3
while hi/lo>1+1e-6:
    m=np.sqrt(lo*hi)
    if ok(A,B1,B2,C1,C2,0.01,0.01,m): hi=m
    else: lo=m
print(hi)
