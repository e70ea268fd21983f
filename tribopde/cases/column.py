"""Kind ``column``: 1-D vertical gas-solid column (fluidization / sedimentation)
run in time with triboelectric charge (being written)."""
