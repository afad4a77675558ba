//! Acceleration of the coupling fixed point (constant, Aitken, IQN-ILS).
