// dub4-place: place recognition (FAB-MAP, thesis §4.2 and §7.2) between two image sequences, against
// its naive-Bayes baseline on the same vocabulary; and the image folders of a stereo log.
//   dub4-place eval --ref DIR --query DIR [--tolerance N] [--vocab FILE] [--model fabmap|naive-bayes|both]
//                   [--spacing M] [--html FILE] [--json] [--quiet]
//   dub4-place export LOG DIR [--spacing M]
// docs/PLACE_RECOGNITION.md has the definitions of the figures.
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "firmware/config/cli_flags.h"
#include "hal/log/text_io.h"
#include "mapstore/vocabulary_file.h"
#include "tools/common/png_io.h"
#include "tools/common/progress.h"
#include "tools/common/vocab_stage.h"
#include "tools/place/image_sequence.h"
#include "tools/place/place_recognition.h"
#include "tools/place/place_report.h"

namespace {

namespace cli = dub4::cli;
namespace fs = std::filesystem;
using dub4::hal::Status;

const char* kProgram = "dub4-place";
const char* kSummary =
    "Place recognition (FAB-MAP) between image sequences, against a naive-Bayes bag of words on the same vocabulary.";

struct EvalOptions {
  std::string ref, query, vocab = dub4::host::shipped_vocabulary_path(), model = "both", html;
  int tolerance = 2;
  double spacing_m = 2;
  bool json = false, quiet = false;
};

cli::Command eval_command(EvalOptions& o) {
  return {"dub4-place eval",
          "",
          "Place recognition between two image sequences. A sequence is a folder of PNG or JPEG files taken in\n"
          "name order (byte order of the file names), or a stereo log directory (calib.yml, left/, ...) whose\n"
          "left images are taken one every --spacing metres of its ground truth (dub4-place export writes such\n"
          "a folder). Every image is converted to gray and described as the pod's SURF-gray cue describes a\n"
          "frame (the same SurfConfig, at most 300 keypoints), each descriptor quantised to a vocabulary word.\n"
          "Each reference image is one place; each query image gets its best place (highest posterior) under\n"
          "FAB-MAP (Chow-Liu tree) and under the naive-Bayes baseline (words independent).\n"
          "Definitions. Query i is correct when its best place b_i satisfies |b_i - i| <= N (--tolerance); it\n"
          "has a true match when i - N <= R - 1 (R reference images). A threshold t on the best place's\n"
          "posterior accepts the queries at or above it (ties accepted together); precision = correct\n"
          "accepted / accepted, recall = correct accepted / queries with a true match. The curve has one point\n"
          "per distinct posterior, from the highest down (posteriors are compared on the logit scale,\n"
          "log p/(1-p), so that confident queries do not all round to p = 1). recall_at_100_precision: the\n"
          "highest recall of a point with precision exactly 1 (0 when the most confident query is wrong).\n"
          "recall_at_1: the recall with every query accepted (the share of queries with a true match whose\n"
          "best place is correct). auc: average precision, sum over points k of (recall_k - recall_{k-1}) *\n"
          "precision_k, recall_0 = 0. Exit status: 0 success, 1 an unreadable input, 2 a bad command line.",
          {cli::required(cli::value("--ref", "DIR", "reference sequence: image folder or stereo log (the places)", o.ref)),
           cli::required(cli::value("--query", "DIR", "query sequence: image folder or stereo log", o.query)),
           cli::value("--tolerance", "N", "query i matches reference i - N .. i + N (images)", o.tolerance, 0, 1000000),
           cli::value("--vocab", "FILE", "vocabulary file (dub4-map vocab; the default is the one the repository ships)",
                      o.vocab),
           cli::custom("--model", "fabmap|naive-bayes|both", "which place models to evaluate", o.model,
                       [&o](const std::string& v, std::string& e) {
                         if (v != "fabmap" && v != "naive-bayes" && v != "both")
                           return e = "'" + v + "' is not fabmap, naive-bayes or both", false;
                         o.model = v;
                         return true;
                       }),
           cli::value("--spacing", "METRES", "log inputs: an image every METRES of ground truth (0: every frame)",
                      o.spacing_m, 0, 1000),
           cli::value("--html", "FILE", "also write the HTML report with both precision-recall curves", o.html),
           cli::flag("--json", "print one JSON object (fabmap and baseline objects) instead of the table", o.json),
           cli::flag("--quiet", "no progress on stderr", o.quiet)},
          nullptr,
          0,
          0};
}

struct ExportOptions {
  std::string log, out;
  double spacing_m = 2;
  bool quiet = false;
};

cli::Command export_command(ExportOptions& o) {
  return {"dub4-place export",
          "LOG DIR",
          "Writes the left images of a stereo log that dub4-place eval would take from it (one every --spacing\n"
          "metres of ground truth) into the new or empty folder DIR as 000000.png, 000001.png, ... (colour as\n"
          "stored), and beside it DIR.frames.txt: each image's log frame and ground-truth path length in metres.",
          {cli::value("--spacing", "METRES", "an image every METRES of ground truth (0: every frame)", o.spacing_m, 0,
                      1000),
           cli::flag("--quiet", "no progress on stderr", o.quiet)},
          [&o, n = 0](const std::string& v, std::string&) mutable {
            (n++ == 0 ? o.log : o.out) = v;
            return true;
          },
          2,
          2};
}

std::string full_help() {
  EvalOptions e;
  ExportOptions x;
  const cli::Command a = eval_command(e), b = export_command(x);
  return cli::help(kProgram, kSummary, {&a, &b});
}

int fail(const std::string& message) {
  std::fprintf(stderr, "dub4-place: %s\n", message.c_str());
  return 1;
}

dub4::host::ProgressStyle style(bool quiet) {
  return quiet ? dub4::host::ProgressStyle::Off : dub4::host::progress_style();
}

Status describe(const std::string& what, const dub4::place::ImageSequence& seq, const dub4::VocabularyView& v,
                bool quiet, std::vector<dub4::place::ImageWords>& out, dub4::place::SequenceInfo& info) {
  dub4::host::ProgressReporter progress("describe " + what, "images", seq.size(), style(quiet));
  const Status st = dub4::place::describe_sequence(seq, v, out, [&](int done, int total) { progress.update(done, total); });
  progress.finish(st ? "" : "failed");
  if (!st) return st;
  info.images = seq.size();
  info.log = seq.from_log();
  double kps = 0, words = 0;
  for (const auto& w : out) kps += w.keypoints, words += double(w.words.size());
  info.mean_keypoints = out.empty() ? 0 : kps / double(out.size());
  info.mean_words = out.empty() ? 0 : words / double(out.size());
  return st;
}

int cmd_eval(int argc, char** argv) {
  EvalOptions o;
  const cli::Command c = eval_command(o);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  std::string error;
  if (!cli::parse(c, argc, argv, error)) return cli::usage_error(error, &c, kProgram);

  dub4::mapstore::PlaceVocabulary vocab;
  if (auto r = dub4::mapstore::read_vocabulary_file(o.vocab, vocab); !r) return fail(r.message);
  dub4::place::ImageSequence ref, query;
  if (Status st = dub4::place::ImageSequence::open(o.ref, o.spacing_m, ref); !st) return fail(st.message);
  if (Status st = dub4::place::ImageSequence::open(o.query, o.spacing_m, query); !st) return fail(st.message);

  dub4::place::PlaceReport report;
  report.ref.dir = o.ref;
  report.query.dir = o.query;
  report.ref.spacing_m = report.query.spacing_m = o.spacing_m;
  report.tolerance = o.tolerance;
  report.vocabulary = o.vocab;
  report.vocabulary_words = int(vocab.vocabulary.word_count);
  std::vector<dub4::place::ImageWords> ref_words, query_words;
  if (Status st = describe("reference", ref, vocab.view(), o.quiet, ref_words, report.ref); !st) return fail(st.message);
  if (Status st = describe("query", query, vocab.view(), o.quiet, query_words, report.query); !st)
    return fail(st.message);

  std::vector<std::vector<std::uint32_t>> places;
  for (const auto& w : ref_words) places.push_back(w.words);
  const dub4::PlaceIndex index = dub4::build_place_index(vocab.tree, vocab.vocabulary.word_count, places);
  if (const char* why = dub4::check_place_index(index.view())) return fail(std::string("place index: ") + why);

  const dub4::FabMapConfig defaults;
  report.p_detect = defaults.p_detect;
  report.p_false = defaults.p_false;
  report.p_new_place = defaults.p_new_place;
  const auto run = [&](dub4::PlaceModel model, const char* key, const char* label) {
    dub4::FabMapConfig cfg = defaults;
    cfg.model = model;
    dub4::place::ModelResult m;
    m.key = key;
    m.label = label;
    if (Status st = dub4::place::match_queries(index, cfg, query_words, m.matches); !st) return st;
    m.curve = dub4::place::precision_recall(m.matches, ref.size(), o.tolerance);
    report.models.push_back(std::move(m));
    return Status::success();
  };
  if (o.model != "naive-bayes")
    if (Status st = run(dub4::PlaceModel::FabMap, "fabmap", "FAB-MAP (Chow-Liu tree)"); !st) return fail(st.message);
  if (o.model != "fabmap")
    if (Status st = run(dub4::PlaceModel::NaiveBayes, "baseline", "naive Bayes (independent words)"); !st)
      return fail(st.message);

  if (!o.html.empty()) {
    const std::string page = dub4::place::place_html(report);
    if (Status st = dub4::hal::write_file(o.html, page.data(), page.size()); !st) return fail(st.message);
  }
  std::printf("%s", o.json ? dub4::place::place_json(report).c_str() : dub4::place::place_text(report).c_str());
  return 0;
}

int cmd_export(int argc, char** argv) {
  ExportOptions o;
  const cli::Command c = export_command(o);
  if (cli::wants_help(argc, argv)) {
    std::printf("%s", cli::help(c).c_str());
    return 0;
  }
  std::string error;
  if (!cli::parse(c, argc, argv, error)) return cli::usage_error(error, &c, kProgram);
  if (!dub4::place::is_log_dir(o.log)) return fail(o.log + ": not a stereo log (no calib.yml)");
  dub4::place::ImageSequence seq;
  if (Status st = dub4::place::ImageSequence::open(o.log, o.spacing_m, seq); !st) return fail(st.message);
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) return fail(o.out + ": cannot create: " + ec.message());
  if (!fs::is_directory(o.out, ec) || !fs::is_empty(o.out, ec)) return fail(o.out + ": not an empty directory");
  dub4::host::ProgressReporter progress("export " + fs::path(o.log).filename().string(), "images", seq.size(),
                                        style(o.quiet));
  dub4::place::OwnedImage image;
  std::string frames = "# image log_frame path_m\n";
  for (int i = 0; i < seq.size(); ++i) {
    if (Status st = seq.read(i, image); !st) return progress.finish("failed"), fail(st.message);
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    if (Status st = dub4::host::write_png((fs::path(o.out) / name).string(), dub4::as_const(image.view())); !st)
      return progress.finish("failed"), fail(st.message);
    char line[96];
    std::snprintf(line, sizeof line, "%06d %d %.3f\n", i, seq.log_frame(i), seq.log_distance_m(i));
    frames += line;
    progress.update(i + 1, seq.size());
  }
  // The frame list is not an image, so the image folder must not hold it: it goes beside the folder.
  fs::path dir = fs::path(o.out).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();  // "DIR/"
  const std::string list = dir.string() + ".frames.txt";
  if (Status st = dub4::hal::write_file(list, frames.data(), frames.size()); !st) return fail(st.message);
  progress.finish();
  std::printf("%s: %d images from %s (every %g m), frames in %s\n", o.out.c_str(), seq.size(), o.log.c_str(),
              o.spacing_m, list.c_str());
  return 0;
}

}  // namespace

static int program_main(int argc, char** argv) {
  if (argc < 2) return cli::usage_error("dub4-place: no command", nullptr, kProgram);
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h") {
    std::printf("%s", full_help().c_str());
    return 0;
  }
  if (cmd == "eval") return cmd_eval(argc - 2, argv + 2);
  if (cmd == "export") return cmd_export(argc - 2, argv + 2);
  return cli::usage_error("dub4-place: unknown command " + cmd, nullptr, kProgram);
}

// Any exception is an error message and exit status 70, never an abort (issue 14).
int main(int argc, char** argv) { return dub4::cli::guarded_main("dub4-place", argc, argv, program_main); }
