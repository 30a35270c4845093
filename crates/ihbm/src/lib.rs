//! IHBM solver (see issue 3).
