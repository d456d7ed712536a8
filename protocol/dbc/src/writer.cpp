// DBC writer (first compiling version: the real one follows).
#include "protocol/dbc/writer.hpp"

namespace agw::protocol::dbc {

std::string write(const Database& /*database*/) {
  return {};
}

}  // namespace agw::protocol::dbc
