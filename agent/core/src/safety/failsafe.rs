//! Fail-safes (SPEC §10). (being written)
