//! System identification (paper II.B). Work in progress.
