# The MAT 5 file that mat_file_test (MatFileTest.WeReadWhatScipyWrites) reads: a state-space model as
# scipy.io.savemat writes it (int32 B, scalars, cell arrays and a char matrix of names). Its output for the
# test is committed as tests/numerics/golden/scipy_written.mat; regenerate it with
#   /usr/bin/python3 tests/numerics/golden/scipy_written.py tests/numerics/golden/scipy_written.mat
# (the test also writes a fresh copy with this script when SciPy is there and reads both).
import sys
try:
    import numpy as np
    import scipy.io
except ImportError:
    sys.exit(77)
scipy.io.savemat(sys.argv[1], {
    'A': np.array([[-1.0, 0.5], [0, -2]]),
    'B': np.array([[1], [0]], dtype=np.int32),
    'C': np.array([[1.0, 1.0]]),
    'D': 0.25,
    'Ts': 0.001,
    'input_names': np.array(['u'], dtype=object),
    'output_names': np.array(['y'], dtype=object),
    'state_names': np.array(['x1', 'x2']),
})
