//! Studies and reports (see issue 6).
