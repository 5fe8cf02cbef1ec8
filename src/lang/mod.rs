//! Placeholder: the .jam language.
