//! Integration scenarios live in `tests/tests/`; the library holds the
//! bodies of the fuzz targets, shared by `fuzz/` and the corpus replay.

pub mod fuzzing;
