#!/usr/bin/env python3
"""Golden case of tests/numerics/regulator_equations_test.cpp: the regulator equations (4.13) of a third-order
plant as one Kronecker-product linear system, solved by numpy (independent of the SB04MD method under test).

  /usr/bin/python3 tests/numerics/golden/regulator_equations.py   (prints Pi, Gam and both residuals)
"""
import numpy as np
np.set_printoptions(precision=17)
A=np.array([[0.,1,0],[0,0,1],[-6,-11,-6]]); B=np.array([[0.],[0],[1]])
P=np.array([[1.,0],[0,0],[0,1]]); S=np.array([[0.,-2],[2,0]])
C=np.array([[1.,0,0]]); D=np.array([[0.2]]); Q=np.array([[0.5,0]])
n,m,s=3,1,2
I_s=np.eye(s); I_n=np.eye(n)
# unknowns [vec Pi (n s); vec Gam (m s)], column-major vec
top=np.hstack([np.kron(S.T,I_n)-np.kron(I_s,A), -np.kron(I_s,B)])
bot=np.hstack([np.kron(I_s,C), np.kron(I_s,D)])
M=np.vstack([top,bot]); rhs=np.concatenate([P.flatten('F'), -Q.flatten('F')])
x=np.linalg.solve(M,rhs)
Pi=x[:n*s].reshape((n,s),order='F'); G=x[n*s:].reshape((m,s),order='F')
print(repr(Pi)); print(repr(G))
print(np.linalg.norm(Pi@S-A@Pi-B@G-P), np.linalg.norm(C@Pi+D@G+Q))
