//! Preallocated sparse Cholesky (in progress).
