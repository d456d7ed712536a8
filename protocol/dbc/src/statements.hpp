// protocol/dbc/src/statements.hpp — internal: the statements that refer to other objects, kept from
// phase 1 (syntax) for phase 2 (resolution), so that their order in the file does not matter.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "protocol/dbc/model.hpp"
#include "protocol/dbc/src/diagnostic_sink.hpp"

namespace agw::protocol::dbc::detail {

struct CommentStatement {
  SourceLocation location;
  AttributeObject object = AttributeObject::kNetwork;  ///< network, node, message, signal, env
  std::uint32_t raw_id = 0;
  std::string name;  ///< node, signal or env-var name
  std::string text;
};

struct DefinitionStatement {
  SourceLocation location;
  AttributeDefinition definition;
};

struct DefaultStatement {
  SourceLocation location;
  bool relation = false;  ///< BA_DEF_DEF_REL_
  std::string name;
  AttributeValue value;
};

struct AttributeStatement {
  SourceLocation location;
  AttributeObject object = AttributeObject::kNetwork;
  std::uint32_t raw_id = 0;
  std::string object_name;  ///< node, signal or env-var name
  std::string name;
  AttributeValue value;
};

struct RelationAttributeStatement {
  SourceLocation location;
  std::uint32_t raw_id = 0;
  RelationAttribute attribute;  ///< message_id/extended filled in by resolution
};

struct ChoicesStatement {
  SourceLocation location;
  bool environment_variable = false;
  std::uint32_t raw_id = 0;
  std::string name;  ///< signal or env-var name
  std::vector<ValueDescription> entries;
};

struct ValueTypeStatement {
  SourceLocation location;
  std::uint32_t raw_id = 0;
  std::string name;
  std::uint32_t type = 0;  ///< 0 integer, 1 float32, 2 float64
};

struct ExtendedMuxStatement {
  SourceLocation location;
  std::uint32_t raw_id = 0;
  std::string signal;
  ExtendedMux mux;
};

struct TransmittersStatement {
  SourceLocation location;
  std::uint32_t raw_id = 0;
  std::vector<std::string> nodes;
};

struct SignalGroupStatement {
  SourceLocation location;
  std::uint32_t raw_id = 0;
  SignalGroup group;  ///< message_id/extended filled in by resolution
};

struct Statements {
  std::vector<DefinitionStatement> definitions;
  std::vector<DefaultStatement> defaults;
  std::vector<CommentStatement> comments;
  std::vector<AttributeStatement> attributes;
  std::vector<RelationAttributeStatement> relation_attributes;
  std::vector<ChoicesStatement> choices;
  std::vector<ValueTypeStatement> value_types;
  std::vector<ExtendedMuxStatement> extended_mux;
  std::vector<TransmittersStatement> transmitters;
  std::vector<SignalGroupStatement> signal_groups;
};

/// Phase 2: applies the statements to `database` (in file order within each kind). References to
/// unknown objects, duplicate definitions and type mismatches are quirks.
void resolve_statements(Database& database, Statements& statements, DiagnosticSink& sink);

}  // namespace agw::protocol::dbc::detail
