"""The tree-file machinery behind :mod:`bt_blind.loader`.

* :mod:`bt_blind.treefile.yamlsrc`: YAML to located nodes (line and column on
  every key and value), with only the standard scalar tags allowed;
* :mod:`bt_blind.treefile.types`: parameter types from annotations or YAML
  type names, value checks, ``--set`` parsing and JSON Schema fragments;
* :mod:`bt_blind.treefile.kinds`: the composite and decorator node kinds,
  their arguments and how each is built with py_trees;
* :mod:`bt_blind.treefile.sources`: tree files by path or shipped name;
* :mod:`bt_blind.treefile.common`: the format's keys and limits, a node's scope;
* :mod:`bt_blind.treefile.params`, :mod:`~bt_blind.treefile.nodes`,
  :mod:`~bt_blind.treefile.subtrees`: the reader's parts (parameters, nodes,
  includes), mixed into the loader;
* :mod:`bt_blind.treefile.loaded`: the result, :class:`LoadedTree` and its nodes.
"""
