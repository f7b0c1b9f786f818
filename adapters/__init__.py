"""Models and prediction sources behind one small interface (:mod:`monosf.adapters.base`), found by name
through a lazy registry (:mod:`monosf.adapters.registry`)."""
