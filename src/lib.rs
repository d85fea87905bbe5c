//! robodraw engine.
