// FAB-MAP core costs (issue 13; the figure: a query <= 5 ms on 10 000 places, one core).
//
// A synthetic world with real co-occurrence: a tree-structured model over 10 000 words (skewed
// marginals, each word's parent among the more frequent words, dependence strengths drawn at
// random), places sampled from it (~300 words each). The Chow-Liu tree is learnt from 5 000 training
// bags of the same model, the map holds 10 000 places; queries are revisits (each of the place's
// words kept with probability 0.6, plus 20 stray words) and unseen places (fresh samples).
// Prints: Chow-Liu training time, index build and prepare() time, the query's median and p99 (and
// recall@1 of the revisits, p_new of both kinds), then the vocabulary: hierarchical k-means
// (branching 10, depth 4) on 600 000 SURF-like descriptors and quantise_words() on 600 of them.
// Single thread throughout.
//
// bench_place [--places N] [--words W] [--queries Q] [--descriptors D] [--no-vocabulary]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <ctime>
#include <vector>

#include "core/common/splitmix64.h"
#include "core/place/chow_liu.h"
#include "core/place/fabmap.h"
#include "core/place/vocabulary.h"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// This thread's CPU time: what the query costs on one core even when other processes share it.
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double uniform(dub4::SplitMix64& rng) { return double(rng.next() >> 11) * (1.0 / 9007199254740992.0); }
double gaussian(dub4::SplitMix64& rng) {
  const double u1 = std::max(uniform(rng), 1e-300), u2 = uniform(rng);
  return std::sqrt(-2 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

double percentile(std::vector<double> v, double q) {
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size())));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

struct TreeModel {
  std::vector<std::uint32_t> parent;
  std::vector<double> p1, p0;
  std::vector<std::uint8_t> z;
  void sample(dub4::SplitMix64& rng, std::vector<std::uint32_t>& bag) {
    bag.clear();
    for (std::size_t q = 0; q < parent.size(); ++q) {
      const double p = parent[q] == q ? p1[q] : (z[parent[q]] ? p1[q] : p0[q]);
      z[q] = uniform(rng) < p;
      if (z[q]) bag.push_back(std::uint32_t(q));
    }
  }
};

// Marginals ~ 1 / (rank + 20)^0.8 scaled to mean_words per bag (capped at 0.5); a word's parent is a
// more frequent word, its dependence r in [0.3, 0.95]: p(z | parent) = r m / m_parent + (1 - r) m.
TreeModel make_model(std::uint32_t W, double mean_words, dub4::SplitMix64& rng) {
  TreeModel m;
  m.parent.resize(W);
  m.p1.resize(W);
  m.p0.resize(W);
  m.z.resize(W);
  std::vector<double> marg(W);
  double total = 0;
  for (std::uint32_t q = 0; q < W; ++q) total += marg[q] = 1.0 / std::pow(double(q) + 20.0, 0.8);
  for (std::uint32_t q = 0; q < W; ++q) marg[q] = std::min(0.5, marg[q] * mean_words / total);
  for (std::uint32_t q = 0; q < W; ++q) {
    if (q == 0) {
      m.parent[q] = 0;
      m.p1[q] = m.p0[q] = marg[q];
      continue;
    }
    const std::uint32_t p = std::uint32_t(rng.next() % std::max<std::uint64_t>(1, q / 2));
    m.parent[q] = p;
    const double r = 0.3 + 0.65 * uniform(rng);
    m.p1[q] = std::min(0.95, r * marg[q] / marg[p] + (1 - r) * marg[q]);
    m.p0[q] = std::max(1e-5, (marg[q] - m.p1[q] * marg[p]) / (1 - marg[p]));
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  std::uint32_t places = 10000, words = 10000, queries = 1000, train_bags = 5000;
  std::size_t descriptors = 600000;
  bool vocabulary = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() { return i + 1 < argc ? std::strtoull(argv[++i], nullptr, 10) : 0ull; };
    if (a == "--places") places = std::uint32_t(next());
    else if (a == "--words") words = std::uint32_t(next());
    else if (a == "--queries") queries = std::uint32_t(next());
    else if (a == "--descriptors") descriptors = std::size_t(next());
    else if (a == "--no-vocabulary") vocabulary = false;
    else return std::fprintf(stderr, "usage: bench_place [--places N] [--words W] [--queries Q] [--descriptors D] [--no-vocabulary]\n"), 2;
  }
  if (places == 0 || words < 2 || queries == 0) return std::fprintf(stderr, "bench_place: sizes must be positive\n"), 2;

  dub4::SplitMix64 rng(2024);
  TreeModel model = make_model(words, 300, rng);

  // Chow-Liu from training bags.
  std::vector<std::vector<std::uint32_t>> bags(train_bags);
  for (auto& b : bags) model.sample(rng, b);
  auto t0 = Clock::now();
  const double cl_c0 = thread_cpu_seconds();
  const std::vector<dub4::ChowLiuNode> tree = dub4::learn_chow_liu(bags, words);
  const double chow_liu_cpu_s = thread_cpu_seconds() - cl_c0;
  const double chow_liu_s = seconds_since(t0);
  if (const char* e = dub4::check_chow_liu(tree.data(), words)) return std::fprintf(stderr, "%s\n", e), 1;
  std::size_t edges_right = 0;
  for (std::uint32_t q = 1; q < words; ++q)
    edges_right += tree[q].parent == model.parent[q] || model.parent[tree[q].parent] == q;

  // The map.
  std::vector<std::vector<std::uint32_t>> place_words(places);
  double mean_place_words = 0;
  std::size_t min_w = SIZE_MAX, max_w = 0;
  for (auto& p : place_words) {
    model.sample(rng, p);
    mean_place_words += double(p.size()) / places;
    min_w = std::min(min_w, p.size());
    max_w = std::max(max_w, p.size());
  }
  t0 = Clock::now();
  const dub4::PlaceIndex index = dub4::build_place_index(tree, words, place_words);
  const double build_s = seconds_since(t0);
  const dub4::PlaceIndexView view = index.view();
  if (const char* e = dub4::check_place_index(view)) return std::fprintf(stderr, "%s\n", e), 1;

  // Queries, generated up front.
  std::vector<std::vector<std::uint32_t>> qs(queries);
  std::vector<std::uint32_t> truth(queries);
  std::uint32_t max_query = 0;
  for (std::uint32_t i = 0; i < queries; ++i) {
    if (i % 4 == 3) {
      model.sample(rng, qs[i]);  // unseen
      truth[i] = UINT32_MAX;
    } else {
      truth[i] = std::uint32_t(rng.next() % places);
      for (std::uint32_t w : place_words[truth[i]])
        if (uniform(rng) < 0.6) qs[i].push_back(w);
      for (int k = 0; k < 20; ++k) qs[i].push_back(std::uint32_t(rng.next() % words));
    }
    max_query = std::max(max_query, std::uint32_t(qs[i].size()));
  }
  // What a query has to visit: the postings of its words and of their tree children.
  std::vector<double> postings, query_postings, active_words;
  {
    std::vector<std::vector<std::uint32_t>> children(words);
    for (std::uint32_t q = 0; q < words; ++q)
      if (tree[q].parent != q) children[tree[q].parent].push_back(q);
    std::vector<std::uint8_t> mark(words, 0);
    for (const auto& q : qs) {
      std::vector<std::uint32_t> s;
      for (std::uint32_t w : q)
        if (!mark[w]) mark[w] = 1, s.push_back(w);
      const std::size_t nq = s.size();
      for (std::size_t i = 0; i < nq; ++i)
        for (std::uint32_t c : children[s[i]])
          if (!mark[c]) mark[c] = 1, s.push_back(c);
      double n = 0, nqp = 0;
      for (std::size_t i = 0; i < s.size(); ++i) {
        const std::uint32_t w = s[i];
        n += index.word_begin[w + 1] - index.word_begin[w], mark[w] = 0;
        if (i < nq) nqp += index.word_begin[w + 1] - index.word_begin[w];
      }
      postings.push_back(n);
      query_postings.push_back(nqp);
      active_words.push_back(double(s.size()));
    }
  }

  std::printf("world: %u words, %u places (words per place: mean %.0f, min %zu, max %zu), %zu postings, %u training bags\n",
              words, places, mean_place_words, min_w, max_w, index.place_words.size(), train_bags);
  std::printf("chow-liu: %.2f s wall, %.2f s thread CPU for %u words from %u bags (%zu of %u edges of the generating tree "
              "recovered)\n",
              chow_liu_s, chow_liu_cpu_s, words, train_bags, edges_right, words - 1);
  std::printf("bytes: tree %zu, place word lists %zu + inverted index %zu, FabMapQuery buffers %zu\n",
              tree.size() * sizeof(dub4::ChowLiuNode), (index.place_begin.size() + index.place_words.size()) * 4,
              (index.word_begin.size() + index.word_places.size()) * 4,
              dub4::FabMapQuery::buffer_bytes(places, words, max_query));
  std::printf("index: build %.3f s; a query visits %.0f postings (median; p99 %.0f) of %.0f words (its own and their tree "
              "children; its own words' postings alone: %.0f)\n",
              build_s, percentile(postings, 0.5), percentile(postings, 0.99), percentile(active_words, 0.5),
              percentile(query_postings, 0.5));

  for (dub4::PlaceModel pm : {dub4::PlaceModel::FabMap, dub4::PlaceModel::NaiveBayes}) {
    dub4::FabMapConfig cfg;
    cfg.model = pm;
    dub4::FabMapQuery fm(places, words, max_query);
    t0 = Clock::now();
    if (!fm.prepare(view, cfg)) return std::fprintf(stderr, "prepare failed\n"), 1;
    const double prepare_s = seconds_since(t0);
    std::vector<dub4::PlaceCandidate> out(10);
    std::vector<double> us, cpu_us;
    int right = 0, revisits = 0;
    std::vector<double> pnew_seen, pnew_unseen;
    for (int rep = 0; rep < 2; ++rep)  // the second pass is timed: a warm cache, as on the pod
      for (std::uint32_t i = 0; i < queries; ++i) {
        double p_new = 0;
        const auto t = Clock::now();
        const double c0 = thread_cpu_seconds();
        const int n = fm.query(view, cfg, qs[i].data(), int(qs[i].size()), out.data(), 10, &p_new);
        const double dc = (thread_cpu_seconds() - c0) * 1e6;
        const double dt = seconds_since(t) * 1e6;
        if (n != 10) return std::fprintf(stderr, "query failed\n"), 1;
        if (rep == 0) continue;
        us.push_back(dt);
        cpu_us.push_back(dc);
        if (truth[i] == UINT32_MAX) {
          pnew_unseen.push_back(p_new);
        } else {
          ++revisits;
          right += out[0].place == truth[i];
          pnew_seen.push_back(p_new);
        }
      }
    std::printf("%s: prepare %.1f ms; query wall median %.3f ms, p99 %.3f ms, max %.3f ms; thread CPU median %.3f ms, "
                "p99 %.3f ms, max %.3f ms (%u queries, %u..%u words); "
                "revisits recall@1 %.3f, median p_new %.3g; unseen median p_new %.3g\n",
                pm == dub4::PlaceModel::FabMap ? "fabmap" : "naive-bayes", prepare_s * 1e3, percentile(us, 0.5) / 1e3,
                percentile(us, 0.99) / 1e3, *std::max_element(us.begin(), us.end()) / 1e3, percentile(cpu_us, 0.5) / 1e3,
                percentile(cpu_us, 0.99) / 1e3, *std::max_element(cpu_us.begin(), cpu_us.end()) / 1e3, queries,
                std::uint32_t(std::min_element(qs.begin(), qs.end(), [](auto& a, auto& b) { return a.size() < b.size(); })->size()),
                max_query, double(right) / revisits, percentile(pnew_seen, 0.5), percentile(pnew_unseen, 0.5));
  }

  if (!vocabulary) return 0;
  // SURF-like descriptors: 3000 prototypes (unit vectors), each descriptor a prototype plus noise,
  // renormalised and quantised as core/features/surf does (round(127 v)).
  std::vector<std::array<double, 64>> protos(3000);
  for (auto& p : protos) {
    double n = 0;
    for (double& x : p) {
      x = gaussian(rng);
      n += x * x;
    }
    for (double& x : p) x /= std::sqrt(n);
  }
  std::vector<dub4::SurfDescriptor> desc(descriptors);
  for (auto& d : desc) {
    const auto& p = protos[rng.next() % protos.size()];
    std::array<double, 64> v;
    double n = 0;
    for (std::size_t j = 0; j < 64; ++j) {
      v[j] = p[j] + 0.08 * gaussian(rng);
      n += v[j] * v[j];
    }
    for (std::size_t j = 0; j < 64; ++j) d.v[j] = std::int8_t(std::lround(127 * v[j] / std::sqrt(n)));
  }
  dub4::VocabularyParams params;  // branching 10, depth 4, 12 iterations
  t0 = Clock::now();
  const double train_c0 = thread_cpu_seconds();
  const dub4::Vocabulary voc = dub4::train_vocabulary(desc.data(), desc.size(), params);
  const double train_cpu_s = thread_cpu_seconds() - train_c0;
  const double train_s = seconds_since(t0);
  if (const char* e = dub4::check_vocabulary(voc.view())) return std::fprintf(stderr, "%s\n", e), 1;
  std::printf("vocabulary: %.1f s wall, %.1f s thread CPU for %zu descriptors -> %u words, %zu nodes, %zu bytes (branching %d, "
              "depth %d, %d iterations)\n",
              train_s, train_cpu_s, desc.size(), voc.word_count, voc.nodes.size(), voc.nodes.size() * sizeof(dub4::VocabNode),
              params.branching, params.depth, params.iterations);
  std::vector<std::uint32_t> out(600);
  std::vector<double> qus, qcpu;
  int distinct = 0;
  for (int rep = 0; rep < 200; ++rep) {
    const dub4::SurfDescriptor* frame = desc.data() + (std::size_t(rep) * 600) % (desc.size() - 600);
    const auto t = Clock::now();
    const double c0 = thread_cpu_seconds();
    distinct = dub4::quantise_words(voc.view(), frame, 600, out.data());
    qcpu.push_back((thread_cpu_seconds() - c0) * 1e6);
    qus.push_back(seconds_since(t) * 1e6);
  }
  std::printf("quantise_words: 600 descriptors wall median %.1f us, p99 %.1f us; thread CPU median %.1f us, p99 %.1f us "
              "(%d distinct words in the last frame)\n",
              percentile(qus, 0.5), percentile(qus, 0.99), percentile(qcpu, 0.5), percentile(qcpu, 0.99), distinct);
  return 0;
}
