# The whole tree, written once at the start of a run (nodes in depth-first order).
builtin_interfaces/Time stamp
string tree_name
soma_msgs/TreeNode[] nodes
