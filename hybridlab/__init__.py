"""hybridlab: a distributed hybrid-test emulator of the station boom crane."""

__version__ = "0.1.0"
