#include "push_keys.hpp"

#include <gtest/gtest.h>

namespace push = tandem::monitor::push;
using push::Key;

TEST(KeyDecoder, ArrowsPagesAndLetters) {
  push::KeyDecoder d;
  EXPECT_EQ(d.feed("\x1b[A\x1b[B\x1b[C\x1b[D"), (std::vector<Key>{Key::up, Key::down, Key::right, Key::left}));
  EXPECT_EQ(d.feed("\x1bOA\x1bOD"), (std::vector<Key>{Key::up, Key::left}));   // application cursor mode
  EXPECT_EQ(d.feed("\x1b[5~\x1b[6~"), (std::vector<Key>{Key::page_up, Key::page_down}));
  EXPECT_EQ(d.feed("+=-_ q\x03"), (std::vector<Key>{Key::stronger, Key::stronger, Key::weaker, Key::weaker, Key::release,
                                                    Key::quit, Key::quit}));
}

TEST(KeyDecoder, ASequenceSplitAcrossReadsWaitsForItsEnd) {
  push::KeyDecoder d;
  EXPECT_TRUE(d.feed("\x1b").empty());
  EXPECT_TRUE(d.feed("[").empty());
  EXPECT_TRUE(d.feed("5").empty());
  EXPECT_EQ(d.feed("~"), std::vector<Key>{Key::page_up});
  EXPECT_TRUE(d.feed("\x1b[").empty());
  EXPECT_EQ(d.feed("A+"), (std::vector<Key>{Key::up, Key::stronger}));
}

TEST(KeyDecoder, OtherKeysAndSequencesAreSkipped) {
  push::KeyDecoder d;
  // F1 (ESC O P), Home (ESC [ 1 ~), Delete (ESC [ 3 ~), a letter, a lone ESC then an arrow.
  EXPECT_EQ(d.feed("\x1bOP\x1b[1~\x1b[3~x\x1bx\x1b[A"), std::vector<Key>{Key::up});
}

TEST(HeldPush, APressPushesUntilTheHoldAfterTheLastPress) {
  push::HeldPush p(4.0, 1.0, 20.0, 0.6);
  EXPECT_FALSE(p.pushing(0.0));
  p.key(Key::up, 1.0);
  EXPECT_EQ(p.force_n(1.0), (std::array<double, 3>{4.0, 0.0, 0.0}));
  p.key(Key::up, 1.5);   // the key repeats: held on
  EXPECT_TRUE(p.pushing(2.05));
  EXPECT_FALSE(p.pushing(2.1));
  EXPECT_EQ(p.force_n(2.2), (std::array<double, 3>{0.0, 0.0, 0.0}));
}

TEST(HeldPush, DirectionsMagnitudeAndRelease) {
  push::HeldPush p(4.0, 1.5, 6.0, 0.6);
  p.key(Key::right, 0.0);
  EXPECT_EQ(p.force_n(0.1), (std::array<double, 3>{0.0, -4.0, 0.0}));
  p.key(Key::stronger, 0.1);
  p.key(Key::stronger, 0.1);   // 7 N capped at 6 N
  EXPECT_EQ(p.force_n(0.2), (std::array<double, 3>{0.0, -6.0, 0.0}));
  p.key(Key::page_up, 0.2);
  EXPECT_EQ(p.force_n(0.3), (std::array<double, 3>{0.0, 0.0, 6.0}));
  p.key(Key::release, 0.3);
  EXPECT_FALSE(p.pushing(0.3));
  for (int i = 0; i < 10; ++i) p.key(Key::weaker, 0.4);
  EXPECT_EQ(p.magnitude_n(), 0.0);
  EXPECT_FALSE(p.key(Key::quit, 0.5));
}
