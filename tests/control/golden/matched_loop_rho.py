# Golden numbers of delay_margin_test (LoopDelayMargin.MatchedControllerIsRebuiltForEveryDelay): the spectral
# radius of x[k+1] = 1.01 x[k] + u[k-d], u = -k(d) x with k(d) = 0.6 / (d + 1), for d = 1..40, from the roots
# of z^{d+1} - 1.01 z^d + k(d).
# Run: /usr/bin/python3 tests/control/golden/matched_loop_rho.py > tests/control/golden/matched_loop_rho.txt
import sys
try:
    import numpy as np
except ImportError:
    sys.exit(77)
for d in range(1, 41):
    print(repr(max(abs(np.roots([1, -1.01] + [0] * (d - 1) + [0.6 / (d + 1)])))))
