# One node of the behavior tree, as the engine numbers it.
uint32 id
# -1 for the root.
int32 parent_id
string name
# Slash-joined names from the root, unique in the tree.
string path
# Registered node type, e.g. Sequence, Retry, PlanGrasp.
string type
# action, condition, control or decorator.
string kind
soma_msgs/KeyValue[] params
