//! Split and local search on sorties (issue 8).
