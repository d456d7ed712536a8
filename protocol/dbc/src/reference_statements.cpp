// The reference statements of phase 1: CM_, BA_DEF_, BA_DEF_DEF_, BA_, BA_DEF_REL_,
// BA_DEF_DEF_REL_, BA_REL_, VAL_, SIG_VALTYPE_, SIG_GROUP_, SG_MUL_VAL_ and BO_TX_BU_ are kept as
// records (statements.hpp) that phase 2 (resolve.cpp) applies to the objects they name, whatever
// their order in the file (see statement_parser.hpp).
#include <fmt/format.h>

#include "protocol/dbc/src/statement_parser.hpp"

namespace agw::protocol::dbc::detail {

bool StatementParser::parse_transmitters(SourceLocation at) {
  return terminated("BO_TX_BU_", statements_.transmitters, [&](TransmittersStatement& s) {
    s.location = at;
    const auto id = expect_message_id("a message id after BO_TX_BU_");
    if (!id || !lex_.expect_char(':', "after the message id")) return false;
    s.raw_id = *id;
    return parse_name_list(s.nodes, "a transmitter name");
  });
}

bool StatementParser::parse_choices(SourceLocation at) {
  return terminated("VAL_", statements_.choices, [&](ChoicesStatement& s) {
    s.location = at;
    lex_.skip_space();
    if (is_digit(lex_.peek()) && !lex_.eof()) {
      const auto id = expect_message_id("a message id after VAL_");
      if (!id) return false;
      s.raw_id = *id;
      auto name = lex_.expect_name("a signal name");
      if (!name) return false;
      s.name = std::move(*name);
    } else {
      auto name = lex_.expect_name("a message id or an environment variable name after VAL_");
      if (!name) return false;
      s.environment_variable = true;
      s.name = std::move(*name);
    }
    return parse_value_descriptions(s.entries);
  });
}

bool StatementParser::parse_comment(SourceLocation at) {
  return terminated("CM_", statements_.comments, [&](CommentStatement& s) {
    s.location = at;
    lex_.skip_space();
    if (!lex_.eof() && lex_.peek() != '"') {
      if (!is_word_char(lex_.peek())) {
        lex_.error_expected("BU_, BO_, SG_, EV_ or a string after CM_");
        return false;
      }
      const SourceLocation kind_at = lex_.here();
      const std::string_view kind = lex_.read_word();
      if (kind == "BU_") {
        s.object = AttributeObject::kNode;
        auto name = lex_.expect_name("a node name after CM_ BU_");
        if (!name) return false;
        s.name = std::move(*name);
      } else if (kind == "EV_") {
        s.object = AttributeObject::kEnvironmentVariable;
        auto name = lex_.expect_name("an environment variable name after CM_ EV_");
        if (!name) return false;
        s.name = std::move(*name);
      } else if (kind == "BO_" || kind == "SG_") {
        s.object = kind == "BO_" ? AttributeObject::kMessage : AttributeObject::kSignal;
        const auto id = expect_message_id(kind == "BO_" ? "a message id after CM_ BO_"
                                                        : "a message id after CM_ SG_");
        if (!id) return false;
        s.raw_id = *id;
        if (kind == "SG_") {
          lex_.skip_space();
          if (!lex_.eof() && lex_.peek() == '"') {
            sink_.quirk(lex_.here(), fmt::format("expected a signal name after CM_ SG_ {}, found "
                                                 "a string; read as the comment of the message",
                                                 *id));
            s.object = AttributeObject::kMessage;
          } else {
            auto name = lex_.expect_name("a signal name after the message id");
            if (!name) return false;
            s.name = std::move(*name);
          }
        }
      } else {
        sink_.error(kind_at, fmt::format("expected BU_, BO_, SG_, EV_ or a string after CM_, "
                                         "found '{}'",
                                         kind));
        return false;
      }
    }
    auto text = lex_.expect_string("the comment string");
    if (!text) return false;
    s.text = std::move(*text);
    return true;
  });
}

bool StatementParser::parse_attribute_definition(SourceLocation at, bool relation) {
  const std::string_view keyword = relation ? "BA_DEF_REL_" : "BA_DEF_";
  return terminated(keyword, statements_.definitions, [&](DefinitionStatement& s) {
    s.location = at;
    AttributeDefinition& definition = s.definition;
    lex_.skip_space();
    if (!lex_.eof() && lex_.peek() != '"') {
      const std::string_view kind = lex_.read_word();
      bool known = true;
      if (relation) {
        if (kind == "BU_BO_REL_") {
          definition.object = AttributeObject::kNodeMessageRelation;
        } else if (kind == "BU_SG_REL_") {
          definition.object = AttributeObject::kNodeSignalRelation;
        } else if (kind == "BU_EV_REL_") {
          definition.object = AttributeObject::kNodeEnvRelation;
        } else {
          known = false;
        }
      } else if (kind == "BU_") {
        definition.object = AttributeObject::kNode;
      } else if (kind == "BO_") {
        definition.object = AttributeObject::kMessage;
      } else if (kind == "SG_") {
        definition.object = AttributeObject::kSignal;
      } else if (kind == "EV_") {
        definition.object = AttributeObject::kEnvironmentVariable;
      } else {
        known = false;
      }
      if (!known) {
        lex_.unread(kind.size());
        lex_.error_expected(relation ? "BU_BO_REL_, BU_SG_REL_ or BU_EV_REL_ after BA_DEF_REL_"
                                     : "BU_, BO_, SG_, EV_ or the attribute name after BA_DEF_");
        return false;
      }
    } else if (relation) {
      lex_.error_expected("BU_BO_REL_, BU_SG_REL_ or BU_EV_REL_ after BA_DEF_REL_");
      return false;
    }
    auto name = lex_.expect_string("the attribute name (a string)");
    if (!name) return false;
    definition.name = std::move(*name);
    lex_.skip_space();
    const std::string_view type = lex_.read_word();
    if (type == "INT" || type == "HEX" || type == "FLOAT") {
      definition.type = type == "INT"   ? AttributeType::kInt
                        : type == "HEX" ? AttributeType::kHex
                                        : AttributeType::kFloat;
      const auto minimum = lex_.expect_double("the minimum of the attribute");
      if (!minimum) return false;
      const auto maximum = lex_.expect_double("the maximum of the attribute");
      if (!maximum) return false;
      definition.minimum = *minimum;
      definition.maximum = *maximum;
    } else if (type == "STRING") {
      definition.type = AttributeType::kString;
    } else if (type == "ENUM") {
      definition.type = AttributeType::kEnum;
      lex_.skip_space();
      while (!lex_.eof() && lex_.peek() == '"') {
        auto value = lex_.expect_string("an enum value");
        if (!value) return false;
        definition.enum_values.push_back(std::move(*value));
        if (!lex_.accept_char(',')) break;
        lex_.skip_space();
      }
    } else {
      lex_.unread(type.size());
      lex_.error_expected("the attribute type INT, HEX, FLOAT, STRING or ENUM");
      return false;
    }
    return true;
  });
}

bool StatementParser::parse_attribute_default(SourceLocation at, bool relation) {
  const std::string_view keyword = relation ? "BA_DEF_DEF_REL_" : "BA_DEF_DEF_";
  return terminated(keyword, statements_.defaults, [&](DefaultStatement& s) {
    s.location = at;
    s.relation = relation;
    auto name = lex_.expect_string("the attribute name (a string)");
    if (!name) return false;
    s.name = std::move(*name);
    auto value = lex_.expect_attribute_value("the default value (a number or a string)");
    if (!value) return false;
    s.value = std::move(*value);
    return true;
  });
}

bool StatementParser::parse_attribute(SourceLocation at) {
  return terminated("BA_", statements_.attributes, [&](AttributeStatement& s) {
    s.location = at;
    auto name = lex_.expect_string("the attribute name (a string) after BA_");
    if (!name) return false;
    s.name = std::move(*name);
    lex_.skip_space();
    if (!lex_.eof() && is_word_char(lex_.peek()) && !is_digit(lex_.peek())) {
      const std::string_view kind = lex_.read_word();
      if (kind == "BU_" || kind == "EV_") {
        s.object = kind == "BU_" ? AttributeObject::kNode : AttributeObject::kEnvironmentVariable;
        auto object =
            lex_.expect_name(kind == "BU_" ? "a node name" : "an environment variable name");
        if (!object) return false;
        s.object_name = std::move(*object);
      } else if (kind == "BO_" || kind == "SG_") {
        s.object = kind == "BO_" ? AttributeObject::kMessage : AttributeObject::kSignal;
        const auto id = expect_message_id("a message id");
        if (!id) return false;
        s.raw_id = *id;
        if (kind == "SG_") {
          auto signal = lex_.expect_name("a signal name");
          if (!signal) return false;
          s.object_name = std::move(*signal);
        }
      } else {
        lex_.unread(kind.size());
        lex_.error_expected("BU_, BO_, SG_, EV_ or the attribute value");
        return false;
      }
    }
    auto value = lex_.expect_attribute_value("the attribute value (a number or a string)");
    if (!value) return false;
    s.value = std::move(*value);
    return true;
  });
}

bool StatementParser::parse_relation_attribute(SourceLocation at) {
  return terminated("BA_REL_", statements_.relation_attributes, [&](RelationAttributeStatement& s) {
    s.location = at;
    auto name = lex_.expect_string("the attribute name (a string) after BA_REL_");
    if (!name) return false;
    s.attribute.name = std::move(*name);
    lex_.skip_space();
    const std::string_view kind = lex_.word_here();
    if (kind != "BU_BO_REL_" && kind != "BU_SG_REL_" && kind != "BU_EV_REL_") {
      lex_.error_expected("BU_BO_REL_, BU_SG_REL_ or BU_EV_REL_");
      return false;
    }
    lex_.read_word();
    auto node = lex_.expect_name("a node name");
    if (!node) return false;
    s.attribute.node = std::move(*node);
    if (kind == "BU_EV_REL_") {
      s.attribute.object = AttributeObject::kNodeEnvRelation;
      auto env = lex_.expect_name("an environment variable name");
      if (!env) return false;
      s.attribute.signal_or_env = std::move(*env);
    } else {
      if (kind == "BU_SG_REL_") {
        s.attribute.object = AttributeObject::kNodeSignalRelation;
        lex_.skip_space();
        if (lex_.word_here() != "SG_") {
          lex_.error_expected("SG_ after the node name");
          return false;
        }
        lex_.read_word();
      } else {
        s.attribute.object = AttributeObject::kNodeMessageRelation;
      }
      const auto id = expect_message_id("a message id");
      if (!id) return false;
      s.raw_id = *id;
      if (kind == "BU_SG_REL_") {
        auto signal = lex_.expect_name("a signal name");
        if (!signal) return false;
        s.attribute.signal_or_env = std::move(*signal);
      }
    }
    auto value = lex_.expect_attribute_value("the attribute value (a number or a string)");
    if (!value) return false;
    s.attribute.value = std::move(*value);
    return true;
  });
}

bool StatementParser::parse_value_type(SourceLocation at) {
  return terminated("SIG_VALTYPE_", statements_.value_types, [&](ValueTypeStatement& s) {
    s.location = at;
    const auto id = expect_message_id("a message id after SIG_VALTYPE_");
    if (!id) return false;
    s.raw_id = *id;
    auto name = lex_.expect_name("a signal name");
    if (!name) return false;
    s.name = std::move(*name);
    lex_.accept_char(':');
    const auto type = lex_.expect_uint("the value type 0 (integer), 1 (float32) or 2 (float64)", 2);
    if (!type) return false;
    s.type = static_cast<std::uint32_t>(*type);
    return true;
  });
}

bool StatementParser::parse_signal_group(SourceLocation at) {
  return terminated("SIG_GROUP_", statements_.signal_groups, [&](SignalGroupStatement& s) {
    s.location = at;
    const auto id = expect_message_id("a message id after SIG_GROUP_");
    if (!id) return false;
    s.raw_id = *id;
    auto name = lex_.expect_name("a signal group name");
    if (!name) return false;
    s.group.name = std::move(*name);
    const auto repetitions = lex_.expect_uint("the repetitions of the signal group", UINT32_MAX);
    if (!repetitions || !lex_.expect_char(':', "after the repetitions")) return false;
    s.group.repetitions = static_cast<std::uint32_t>(*repetitions);
    return parse_name_list(s.group.signal_names, "a signal name");
  });
}

bool StatementParser::parse_extended_mux(SourceLocation at) {
  return terminated("SG_MUL_VAL_", statements_.extended_mux, [&](ExtendedMuxStatement& s) {
    s.location = at;
    const auto id = expect_message_id("a message id after SG_MUL_VAL_");
    if (!id) return false;
    s.raw_id = *id;
    auto signal = lex_.expect_name("the multiplexed signal name");
    if (!signal) return false;
    s.signal = std::move(*signal);
    auto switch_name = lex_.expect_name("the multiplexor signal name");
    if (!switch_name) return false;
    s.mux.switch_name = std::move(*switch_name);
    while (true) {
      lex_.skip_space();
      const SourceLocation range_at = lex_.here();
      const auto low = lex_.expect_uint("a multiplexer value range 'low-high'");
      if (!low || !lex_.expect_char('-', "between the low and high value of the range")) {
        return false;
      }
      const auto high = lex_.expect_uint("the high value of the range");
      if (!high) return false;
      if (*high < *low) {
        sink_.error(range_at,
                    fmt::format("range {}-{} is empty (expected low <= high)", *low, *high));
        return false;
      }
      s.mux.ranges.push_back(MuxRange{*low, *high});
      if (!lex_.accept_char(',')) break;
    }
    return true;
  });
}

}  // namespace agw::protocol::dbc::detail
