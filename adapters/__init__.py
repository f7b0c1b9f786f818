"""Models and prediction sources behind one small interface (:mod:`adapters.base`), found by name
through a lazy registry (:mod:`adapters.registry`)."""
