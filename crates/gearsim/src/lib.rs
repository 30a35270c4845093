//! RK45 time integration (see issue 5).
