// A file that breaks two rules: the layer check must fail on this tree.
#include <nlohmann/json.hpp>
#include "server/net/http_session.h"
