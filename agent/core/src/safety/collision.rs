//! Collision queries for the emergency layer. (being written)
