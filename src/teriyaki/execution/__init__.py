"""Simultaneous planning and execution: a producer streams actions into a FIFO buffer, the SPEM
monitor checks each one against the latest observed state and the current goal before dispatch."""
