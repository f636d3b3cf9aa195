//! The XPBD drape (OWNER: the simulation helper).
