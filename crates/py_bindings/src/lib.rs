//! Python bindings of drape (OWNER: the bindings helper).
