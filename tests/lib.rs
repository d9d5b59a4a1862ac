//! Multi-process integration tests: see the files in this folder.
