//! The library facade the Python package calls (`python/`).
