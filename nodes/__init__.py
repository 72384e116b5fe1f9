"""The lab: its roles as pure step functions (`roles`) and the process runtime that puts each on the
wire and keeps them in lockstep (`runtime`)."""
