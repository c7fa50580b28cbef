/// @file Ranks.h
/// @brief The processes a run is split over (MPI ranks, issue 15), as the library sees them:
/// who this is, how many there are, and one collective, all-gather. The library never calls
/// MPI itself; `vdb_hatch` built with -DVDBHATCH_MPI=ON passes an implementation
/// (tools/Mpi.h). Bytes travel as the machine lays them out: every rank runs the same build.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

namespace vdbhatch {

class Ranks {
public:
    virtual ~Ranks() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    /// Every rank's @a mine, in rank order, on every rank. Collective: every rank calls it,
    /// the same number of times, in the same order.
    virtual std::vector<std::vector<unsigned char>> allGather(
        const std::vector<unsigned char>& mine) = 0;
};

/// Whether @a ranks' member is the first, which writes a split run's outputs; true without
/// ranks (one process).
inline bool firstRank(const Ranks* ranks) { return !ranks || ranks->rank() == 0; }

/// The part [first, second) of @a count items, in order, that rank @a rank of @a size takes:
/// contiguous runs of sizes that differ by at most one.
inline std::pair<std::size_t, std::size_t> rankShare(std::size_t count, int rank, int size) {
    const auto r = std::size_t(rank), n = std::size_t(size);
    return {count * r / n, count * (r + 1) / n};
}

/// The part of @a count items this process takes: its rankShare under @a ranks, all of them
/// without.
inline std::pair<std::size_t, std::size_t> ownShare(const Ranks* ranks, std::size_t count) {
    return ranks ? rankShare(count, ranks->rank(), ranks->size())
                 : std::pair<std::size_t, std::size_t>(0, count);
}

/// Appends trivially copyable values to a byte buffer.
class ByteWriter {
public:
    explicit ByteWriter(std::vector<unsigned char>& out) : mOut(out) {}
    template <typename T>
    void put(const T& value) {
        static_assert(std::is_trivially_copyable_v<T>);
        const auto* p = reinterpret_cast<const unsigned char*>(&value);
        mOut.insert(mOut.end(), p, p + sizeof(T));
    }
    template <typename T>
    void putVector(const std::vector<T>& values) {
        static_assert(std::is_trivially_copyable_v<T>);
        put(values.size());
        const auto* p = reinterpret_cast<const unsigned char*>(values.data());
        mOut.insert(mOut.end(), p, p + values.size() * sizeof(T));
    }

private:
    std::vector<unsigned char>& mOut;
};

/// Reads what a ByteWriter wrote, in the same order; a short buffer is a logic error.
class ByteReader {
public:
    explicit ByteReader(const std::vector<unsigned char>& in) : mIn(in) {}
    template <typename T>
    T get() {
        static_assert(std::is_trivially_copyable_v<T>);
        T value;
        take(&value, sizeof(T));
        return value;
    }
    template <typename T>
    void getVector(std::vector<T>& values) {
        values.resize(get<std::size_t>());
        take(values.data(), values.size() * sizeof(T));
    }
    bool done() const { return mAt == mIn.size(); }

private:
    void take(void* to, std::size_t bytes) {
        if (bytes > mIn.size() - mAt) throw std::logic_error("ByteReader: buffer too short");
        if (bytes) std::memcpy(to, mIn.data() + mAt, bytes);
        mAt += bytes;
    }
    const std::vector<unsigned char>& mIn;
    std::size_t mAt = 0;
};

/// All-gathers @a mine over @a ranks and calls @a visit(rank, reader) for every other rank's
/// bytes, in rank order. Collective, as Ranks::allGather.
template <typename F>
void gatherFromOthers(Ranks& ranks, const std::vector<unsigned char>& mine, F&& visit) {
    const std::vector<std::vector<unsigned char>> all = ranks.allGather(mine);
    for (int r = 0; r < ranks.size(); ++r) {
        if (r == ranks.rank()) continue;
        ByteReader in(all[std::size_t(r)]);
        visit(r, in);
    }
}

/// Each rank has filled its share (rankShare) of every one of @a values, vectors of one length;
/// all gather the other ranks' shares into place, so every rank holds every value. Collective.
template <typename... T>
void gatherShares(Ranks& ranks, std::vector<T>&... values) {
    const std::size_t count = std::get<0>(std::tie(values...)).size();
    const auto [first, last] = rankShare(count, ranks.rank(), ranks.size());
    std::vector<unsigned char> mine;
    ByteWriter out(mine);
    (out.putVector(std::vector<T>(values.begin() + std::ptrdiff_t(first),
                                  values.begin() + std::ptrdiff_t(last))),
     ...);
    gatherFromOthers(ranks, mine, [&](int r, ByteReader& in) {
        // Named, not bound: a lambda cannot capture a structured binding in C++17.
        const std::pair<std::size_t, std::size_t> theirs = rankShare(count, r, ranks.size());
        const std::size_t from = theirs.first, to = theirs.second;
        const auto take = [&](auto& into) {
            std::remove_reference_t<decltype(into)> sent;
            in.getVector(sent);
            if (sent.size() != to - from || into.size() != count) {
                throw std::logic_error("gatherShares: a rank sent another share");
            }
            std::copy(sent.begin(), sent.end(), into.begin() + std::ptrdiff_t(from));
        };
        (take(values), ...);
    });
}

}  // namespace vdbhatch
