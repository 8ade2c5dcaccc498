//! Message and recording types.
