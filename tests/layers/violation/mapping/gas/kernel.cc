// mapping/ with a thread: the layer check must fail on this tree.
#include <thread>
