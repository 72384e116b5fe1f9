"""The wire contract between nodes (messages, codec, keys, lockstep protocol). Not built yet."""
