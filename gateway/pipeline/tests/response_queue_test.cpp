// ResponseQueue: a response refused for a full TX queue or a down link is retried in order and
// sent once; nothing is lost silently (expiry and overflow are counted).
#include "gateway/pipeline/response_queue.hpp"

#include <gtest/gtest.h>

#include "gateway/pipeline/tests/pipeline_test_support.hpp"
#include "gateway/security/clock.hpp"

namespace agw::gateway::pipeline {
namespace {

const commands::CommandFrameCodec& codec() {
  static const commands::CommandFrameCodec c = [] {
    auto r = commands::CommandFrameCodec::create(test::parse_dbc(test::project_dbc_text()));
    if (!r) {
      ADD_FAILURE() << r.error();
      std::abort();
    }
    return std::move(*r);
  }();
  return c;
}

commands::Response read_parameter_ack(std::uint8_t index) {
  commands::Response r;
  r.command = static_cast<std::uint8_t>(commands::CommandCode::kReadParameter);
  r.payload = commands::ParameterPayload{index, 1.0f};
  return r;
}

TEST(ResponseQueue, SentAtOnceWhenTheQueueAcceptsIt) {
  test::RecordingTransmitter tx;
  security::ManualClock clock;
  ResponseQueue q(codec(), tx, clock);
  q.send(read_parameter_ack(1));
  ASSERT_EQ(tx.frames.size(), 1u);
  EXPECT_EQ(tx.frames[0].id, 0x6F8u);
  EXPECT_EQ(tx.frames[0].data[0], 10);
  EXPECT_EQ(q.pending(), 0u);
  EXPECT_EQ(q.counters().sent, 1u);
}

TEST(ResponseQueue, RefusedResponsesAreRetriedInOrder) {
  test::RecordingTransmitter tx;
  security::ManualClock clock;
  ResponseQueue q(codec(), tx, clock);
  tx.result = can::SendResult::kQueueFull;
  q.send(read_parameter_ack(1));
  tx.result = can::SendResult::kLinkDown;
  q.send(read_parameter_ack(2));
  EXPECT_EQ(q.pending(), 2u);
  q.flush();  // still refused
  EXPECT_EQ(q.pending(), 2u);
  tx.result = can::SendResult::kSent;
  q.send(read_parameter_ack(3));  // queues behind the waiting ones, order is kept
  EXPECT_TRUE(tx.frames.empty());
  q.flush();
  ASSERT_EQ(tx.frames.size(), 3u);
  EXPECT_EQ(tx.frames[0].data[3], 1);  // ParameterIndex byte
  EXPECT_EQ(tx.frames[1].data[3], 2);
  EXPECT_EQ(tx.frames[2].data[3], 3);
  EXPECT_EQ(q.pending(), 0u);
  EXPECT_EQ(q.counters().sent, 3u);
  EXPECT_EQ(q.counters().deferred, 3u);
}

TEST(ResponseQueue, OldResponsesExpireCounted) {
  test::RecordingTransmitter tx;
  security::ManualClock clock;
  ResponseQueue q(codec(), tx, clock, std::chrono::milliseconds(1000));
  tx.result = can::SendResult::kQueueFull;
  q.send(read_parameter_ack(1));
  clock.advance(std::chrono::milliseconds(600));
  q.send(read_parameter_ack(2));
  clock.advance(std::chrono::milliseconds(600));  // the first is 1.2 s old, the second 0.6 s
  tx.result = can::SendResult::kSent;
  q.flush();
  ASSERT_EQ(tx.frames.size(), 1u);
  EXPECT_EQ(tx.frames[0].data[3], 2);
  EXPECT_EQ(q.counters().expired, 1u);
}

TEST(ResponseQueue, FullQueueDropsTheOldestCounted) {
  test::RecordingTransmitter tx;
  security::ManualClock clock;
  ResponseQueue q(codec(), tx, clock);
  tx.result = can::SendResult::kQueueFull;
  for (unsigned i = 0; i < ResponseQueue::kCapacity + 3; ++i)
    q.send(read_parameter_ack(static_cast<std::uint8_t>(i)));
  EXPECT_EQ(q.pending(), ResponseQueue::kCapacity);
  EXPECT_EQ(q.counters().overflowed, 3u);
  tx.result = can::SendResult::kSent;
  q.flush();
  ASSERT_EQ(tx.frames.size(), ResponseQueue::kCapacity);
  EXPECT_EQ(tx.frames.front().data[3], 3);
}

}  // namespace
}  // namespace agw::gateway::pipeline
