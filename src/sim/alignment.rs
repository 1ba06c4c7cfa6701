//! Table V (std only): placeholder
