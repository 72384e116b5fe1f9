"""The process runtime of the lab roles: the zenoh shell of one role, the coordinator's barrier, the
launcher, the in-process runner (the same lockstep without zenoh) and the compile-once warm-up."""
