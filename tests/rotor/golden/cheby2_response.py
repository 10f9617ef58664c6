# Golden numbers of rotor_models_test (RotorModelsTest.ChebyshevTwoMatchesScipy): |H(j 2 pi f)| of the analog
# Chebyshev II low-pass scipy.signal.cheby2(8, 30, 2 pi 4000, analog=True) at f = 100, 1000, 2000, 3000, 4000,
# 5000, 8000 Hz.
# Run: /usr/bin/python3 tests/rotor/golden/cheby2_response.py > tests/rotor/golden/cheby2_response.txt
import sys
try:
    import numpy as np
    import scipy.signal as s
except ImportError:
    sys.exit(77)
b, a = s.cheby2(8, 30, 2 * np.pi * 4000, analog=True)
w, h = s.freqs(b, a, worN=2 * np.pi * np.array([100., 1000., 2000., 3000., 4000., 5000., 8000.]))
print(' '.join(repr(v) for v in np.abs(h)))
