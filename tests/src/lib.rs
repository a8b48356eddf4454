//! End-to-end tests of the backseat daemon live in `tests/tests/`; this
//! library holds the helpers they share (locating `../shared/fixtures`).
#![warn(missing_docs)]
#![deny(unsafe_code)]
