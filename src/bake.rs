//! UV-space bake (in progress)
