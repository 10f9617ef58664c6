# Golden numbers of delay_margin_test (LoopDelayMargin.ScalarLoopMatchesTheRootsOfItsCharacteristicPolynomial):
# the spectral radius of x[k+1] = 1.03 x[k] + u[k-d], u = -0.2 x, for d = 1..40, from the roots of its
# characteristic polynomial z^{d+1} - 1.03 z^d + 0.2.
# Run: /usr/bin/python3 tests/control/golden/scalar_loop_rho.py > tests/control/golden/scalar_loop_rho.txt
import sys
try:
    import numpy as np
except ImportError:
    sys.exit(77)
for d in range(1, 41):
    print(repr(max(abs(np.roots([1, -1.03] + [0] * (d - 1) + [0.2])))))
