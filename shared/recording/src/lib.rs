//! Recording runs to MCAP. Work in progress.
