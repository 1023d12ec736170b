//! Host side of SE-Sync.
