"""Suite-wide test setup.

BLAS runs one thread in the tests. The toolkit's linear algebra is on small matrices (tens of
states, thousands of frequencies batched), where OpenBLAS threads only contend: on the
project's shared 2-core machine the D-K iteration tests ran 3-5x slower with them. This file
is loaded before numpy is imported, so the limit takes effect; an explicit setting wins.
"""

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
