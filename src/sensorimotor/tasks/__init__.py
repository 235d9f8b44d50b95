"""Tasks: a dataset and models in, a result out (recognition, transfer, ordering, fit detection)."""
