"""Exploration data: the HDF5 schema, shard writer/reader, collection and the training windows."""
