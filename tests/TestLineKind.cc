// The table of line kinds (LineKind.h): rows in enumerator order, unique names and layers,
// the codes a stroke file may store (traced kinds only), and names that round-trip.
#include <gtest/gtest.h>
#include <vdbhatch/LineKind.h>

#include <set>
#include <string>

namespace vdbhatch {
namespace {

TEST(TestLineKind, RowsAreInEnumeratorOrder) {
    const auto& kinds = lineKinds();
    ASSERT_EQ(kinds.size(), kLineKindCount);
    for (std::size_t i = 0; i < kinds.size(); ++i) {
        EXPECT_EQ(lineKindIndex(kinds[i].kind), i) << kinds[i].name;
        EXPECT_EQ(&lineKindInfo(kinds[i].kind), &kinds[i]);
    }
    // The codes stroke files store never change.
    EXPECT_EQ(static_cast<int>(LineKind::Hatch), 0);
    EXPECT_EQ(static_cast<int>(LineKind::Cross), 1);
    EXPECT_EQ(static_cast<int>(LineKind::Silhouette), 2);
}

TEST(TestLineKind, NamesAndLayersAreUnique) {
    std::set<std::string> names, layers;
    for (const LineKindInfo& k : lineKinds()) {
        ASSERT_NE(k.name, nullptr);
        ASSERT_NE(k.layer, nullptr);
        ASSERT_NE(k.countNoun, nullptr);
        EXPECT_FALSE(std::string(k.name).empty());
        EXPECT_FALSE(std::string(k.layer).empty());
        EXPECT_FALSE(std::string(k.countNoun).empty());
        // Names become option values, OBJ groups and report keys: no spaces.
        EXPECT_EQ(std::string(k.name).find(' '), std::string::npos) << k.name;
        EXPECT_TRUE(names.insert(k.name).second) << "duplicate name " << k.name;
        EXPECT_TRUE(layers.insert(k.layer).second) << "duplicate layer " << k.layer;
        EXPECT_STREQ(lineKindName(k.kind), k.name);
    }
    EXPECT_STREQ(lineKindName(LineKind::Hatch), "hatch");
    EXPECT_STREQ(lineKindName(LineKind::Cross), "cross");
    EXPECT_STREQ(lineKindName(LineKind::Silhouette), "silhouette");
}

TEST(TestLineKind, RidgesAndValleysAreTracedCentrelines) {
    for (LineKind k : {LineKind::Ridge, LineKind::Valley}) {
        EXPECT_TRUE(lineKindInfo(k).traced);
        EXPECT_FALSE(lineKindInfo(k).toned);
    }
    EXPECT_STREQ(lineKindName(LineKind::Ridge), "ridge");
    EXPECT_STREQ(lineKindName(LineKind::Valley), "valley");
}

TEST(TestLineKind, HatchesAndCrossesAreTracedAndSilhouettesAreNot) {
    EXPECT_TRUE(lineKindInfo(LineKind::Hatch).traced);
    EXPECT_TRUE(lineKindInfo(LineKind::Cross).traced);
    EXPECT_FALSE(lineKindInfo(LineKind::Silhouette).traced);
    EXPECT_TRUE(lineKindInfo(LineKind::Hatch).toned);
    EXPECT_TRUE(lineKindInfo(LineKind::Cross).toned);
    EXPECT_FALSE(lineKindInfo(LineKind::Silhouette).toned);
}

TEST(TestLineKind, TracedKindFromCodeAcceptsOnlyTracedKinds) {
    EXPECT_EQ(tracedKindFromCode(0), LineKind::Hatch);
    EXPECT_EQ(tracedKindFromCode(1), LineKind::Cross);
    // Silhouettes are found when drawing, never stored.
    EXPECT_FALSE(tracedKindFromCode(2).has_value());
    EXPECT_EQ(tracedKindFromCode(3), LineKind::Ridge);
    EXPECT_EQ(tracedKindFromCode(4), LineKind::Valley);
    EXPECT_FALSE(tracedKindFromCode(5).has_value());
    EXPECT_FALSE(tracedKindFromCode(255).has_value());
    // Every code: accepted exactly when it is a traced row's.
    for (int code = 0; code < 256; ++code) {
        const auto kind = tracedKindFromCode(static_cast<std::uint8_t>(code));
        const bool traced = code < int(kLineKindCount) && lineKinds()[std::size_t(code)].traced;
        EXPECT_EQ(kind.has_value(), traced) << code;
        if (kind) {
            EXPECT_EQ(static_cast<int>(*kind), code);
        }
    }
}

TEST(TestLineKind, LineKindFromNameRoundTrips) {
    for (const LineKindInfo& k : lineKinds()) {
        const auto kind = lineKindFromName(k.name);
        ASSERT_TRUE(kind.has_value()) << k.name;
        EXPECT_EQ(*kind, k.kind);
        EXPECT_STREQ(lineKindName(*kind), k.name);
    }
    for (const char* bad :
         {"", "Hatch", "HATCH", "hatches", "hatch ", " cross", "silhouettes", "contour", "0"}) {
        EXPECT_FALSE(lineKindFromName(bad).has_value()) << "'" << bad << "'";
    }
}

}  // namespace
}  // namespace vdbhatch
