"""The environment variables that fix the BLAS and OpenMP thread counts.

mjsat's matrices are small (at most 80 × 3961): on a loaded machine extra
BLAS threads only contend, and one thread everywhere keeps the summation
order, hence the last bits of every result, the same.  The libraries read
the variables once, when numpy loads, so this module imports nothing: a
program sets them from here before its first numpy import.
"""

#: The variables of OpenBLAS, OpenMP and MKL, in the order they are set.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

#: Each variable at one thread (a fresh copy per use: ``dict(ONE_THREAD_ENV)``).
ONE_THREAD_ENV = dict.fromkeys(BLAS_THREAD_VARIABLES, "1")
