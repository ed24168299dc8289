# tests for core/topology
