// protocol/tests/shared_corpus.hpp — the shared DBC corpus (${AGW_SHARED_DIR}/dbc-corpus) is
// read when present: a checkout without ../shared skips the corpus tests, saying so;
// with ../shared there, a missing or shrunken corpus is a failure (each test checks it).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>

#define AGW_SKIP_WITHOUT_SHARED_DIR()                                                       \
  do {                                                                                      \
    if (!std::filesystem::is_directory(AGW_SHARED_DIR))                                     \
      GTEST_SKIP() << "no shared directory at " << AGW_SHARED_DIR                           \
                   << ": the DBC corpus conformance tests read it only when it is present"; \
  } while (false)
