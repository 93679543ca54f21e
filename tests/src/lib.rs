//! The end-to-end tests live in `tests/`: they launch the real `hexapod` binary and its agents.
