"""Jobs: scene files (schema, validation, module cache, plan, execution, rendering), ensembles on Dask and their results store."""
