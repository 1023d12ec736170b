//! Streaming g2o reader and writer (in progress).
