//! The analytical buckling model.
