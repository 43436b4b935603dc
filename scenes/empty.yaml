# The empty table: no objects (the baseline's empty-table runs).
name: empty
objects: []
