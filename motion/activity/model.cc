#include "motion/activity/model.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <utility>

#include "motion/activity/dsads.h"
#include "motion/activity/evaluation.h"

namespace ambulo::motion::activity {
namespace {

constexpr char kMagic[8] = {'A', 'M', 'B', 'A', 'C', 'T', '\0', '\0'};

class Writer {
 public:
  void Raw(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
  void U8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void U32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) U8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void U64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) U8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void I32(int v) { U32(static_cast<std::uint32_t>(v)); }
  void F64(double v) { U64(std::bit_cast<std::uint64_t>(v)); }
  void F32(float v) { U32(std::bit_cast<std::uint32_t>(v)); }
  void Str(const std::string& s) {
    U32(static_cast<std::uint32_t>(s.size()));
    Raw(s.data(), s.size());
  }
  void VecI32(const std::vector<int>& v) {
    U32(static_cast<std::uint32_t>(v.size()));
    for (int x : v) I32(x);
  }
  void VecF64(const std::vector<double>& v) {
    U32(static_cast<std::uint32_t>(v.size()));
    for (double x : v) F64(x);
  }
  void VecF32(const std::vector<float>& v) {
    U32(static_cast<std::uint32_t>(v.size()));
    for (float x : v) F32(x);
  }
  void VecStr(const std::vector<std::string>& v) {
    U32(static_cast<std::uint32_t>(v.size()));
    for (const std::string& s : v) Str(s);
  }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  bool ok() const { return ok_; }
  bool Need(std::size_t n) {
    if (!ok_ || in_.size() - pos_ < n) ok_ = false;
    return ok_;
  }
  std::uint8_t U8() {
    if (!Need(1)) return 0;
    return static_cast<std::uint8_t>(in_[pos_++]);
  }
  std::uint32_t U32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(U8()) << (8 * i);
    return v;
  }
  std::uint64_t U64() {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(U8()) << (8 * i);
    return v;
  }
  int I32() { return static_cast<int>(U32()); }
  double F64() { return std::bit_cast<double>(U64()); }
  float F32() { return std::bit_cast<float>(U32()); }
  // A length, bounded by the bytes left (each element takes at least `min_size` bytes).
  std::size_t Len(std::size_t min_size) {
    const std::size_t n = U32();
    if (!ok_ || n * min_size > in_.size() - pos_) {
      ok_ = false;
      return 0;
    }
    return n;
  }
  std::string Str() {
    const std::size_t n = Len(1);
    if (!Need(n)) return {};
    std::string s(in_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  std::vector<int> VecI32() {
    std::vector<int> v(Len(4));
    for (int& x : v) x = I32();
    return v;
  }
  std::vector<double> VecF64() {
    std::vector<double> v(Len(8));
    for (double& x : v) x = F64();
    return v;
  }
  std::vector<float> VecF32() {
    std::vector<float> v(Len(4));
    for (float& x : v) x = F32();
    return v;
  }
  std::vector<std::string> VecStr() {
    std::vector<std::string> v(Len(4));
    for (std::string& s : v) s = Str();
    return v;
  }
  bool AtEnd() const { return pos_ == in_.size(); }

 private:
  std::string_view in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

void WriteRule(Writer& w, const NodeRule& r) {
  w.U8(static_cast<std::uint8_t>(r.type));
  switch (r.type) {
    case RuleType::kGaussianNb:
      w.I32(r.gnb.num_classes);
      w.VecI32(r.gnb.features);
      w.VecF64(r.gnb.log_prior);
      w.VecF64(r.gnb.mean);
      w.VecF64(r.gnb.var);
      break;
    case RuleType::kKernelNb:
      w.I32(r.knb.num_classes);
      w.VecI32(r.knb.features);
      w.VecF64(r.knb.log_prior);
      w.I32(r.knb.grid_points);
      w.VecF64(r.knb.grid_lo);
      w.VecF64(r.knb.grid_step);
      w.VecF64(r.knb.bandwidth);
      w.VecF32(r.knb.log_density);
      break;
    case RuleType::kSvmLinear:
    case RuleType::kSvmRbf:
      w.I32(r.svm.num_classes);
      w.VecI32(r.svm.features);
      w.U8(static_cast<std::uint8_t>(r.svm.kernel));
      w.F64(r.svm.c);
      w.F64(r.svm.gamma);
      w.F64(r.svm.margin_scale);
      w.VecF64(r.svm.center);
      w.VecF64(r.svm.scale);
      w.I32(r.svm.num_support_vectors);
      w.VecF32(r.svm.support_vectors);
      w.U32(static_cast<std::uint32_t>(r.svm.pairs.size()));
      for (const SvmModel::Pair& p : r.svm.pairs) {
        w.I32(p.a);
        w.I32(p.b);
        w.F64(p.rho);
        w.VecI32(p.sv_index);
        w.VecF64(p.alpha);
      }
      break;
  }
}

Status ReadRule(Reader& r, NodeRule& rule) {
  const std::uint8_t type = r.U8();
  if (type > 3) return DataLoss("activity model: unknown rule type " + std::to_string(type));
  rule.type = static_cast<RuleType>(type);
  switch (rule.type) {
    case RuleType::kGaussianNb:
      rule.gnb.num_classes = r.I32();
      rule.gnb.features = r.VecI32();
      rule.gnb.log_prior = r.VecF64();
      rule.gnb.mean = r.VecF64();
      rule.gnb.var = r.VecF64();
      break;
    case RuleType::kKernelNb:
      rule.knb.num_classes = r.I32();
      rule.knb.features = r.VecI32();
      rule.knb.log_prior = r.VecF64();
      rule.knb.grid_points = r.I32();
      rule.knb.grid_lo = r.VecF64();
      rule.knb.grid_step = r.VecF64();
      rule.knb.bandwidth = r.VecF64();
      rule.knb.log_density = r.VecF32();
      break;
    case RuleType::kSvmLinear:
    case RuleType::kSvmRbf: {
      rule.svm.num_classes = r.I32();
      rule.svm.features = r.VecI32();
      const std::uint8_t kernel = r.U8();
      if (kernel > 1) return DataLoss("activity model: unknown SVM kernel");
      rule.svm.kernel = static_cast<SvmKernel>(kernel);
      rule.svm.c = r.F64();
      rule.svm.gamma = r.F64();
      rule.svm.margin_scale = r.F64();
      rule.svm.center = r.VecF64();
      rule.svm.scale = r.VecF64();
      rule.svm.num_support_vectors = r.I32();
      rule.svm.support_vectors = r.VecF32();
      const std::size_t pairs = r.Len(16);
      for (std::size_t i = 0; i < pairs && r.ok(); ++i) {
        SvmModel::Pair p;
        p.a = r.I32();
        p.b = r.I32();
        p.rho = r.F64();
        p.sv_index = r.VecI32();
        p.alpha = r.VecF64();
        rule.svm.pairs.push_back(std::move(p));
      }
      break;
    }
  }
  return Status::Ok();
}

// Structural consistency, so that a corrupt model cannot index out of bounds.
Status CheckRule(const NodeRule& rule, int num_features, int num_children) {
  auto bad = [](const std::string& what) { return DataLoss("activity model: " + what); };
  const std::vector<int>& f = rule.features();
  for (int i : f) {
    if (i < 0 || i >= num_features) return bad("feature index out of range");
  }
  const std::size_t nf = f.size();
  switch (rule.type) {
    case RuleType::kGaussianNb: {
      const GaussianNb& m = rule.gnb;
      const std::size_t nc = static_cast<std::size_t>(num_children);
      if (m.num_classes != num_children || m.log_prior.size() != nc ||
          m.mean.size() != nc * nf || m.var.size() != nc * nf) {
        return bad("Gaussian NB sizes do not match");
      }
      break;
    }
    case RuleType::kKernelNb: {
      const KernelNb& m = rule.knb;
      const std::size_t nc = static_cast<std::size_t>(num_children);
      if (m.num_classes != num_children || m.log_prior.size() != nc || m.grid_points < 2 ||
          m.grid_lo.size() != nf || m.grid_step.size() != nf || m.bandwidth.size() != nc * nf ||
          m.log_density.size() != nc * nf * static_cast<std::size_t>(m.grid_points)) {
        return bad("kernel NB sizes do not match");
      }
      break;
    }
    case RuleType::kSvmLinear:
    case RuleType::kSvmRbf: {
      const SvmModel& m = rule.svm;
      if (m.num_classes != num_children || m.center.size() != nf || m.scale.size() != nf ||
          m.num_support_vectors < 0 ||
          m.support_vectors.size() != static_cast<std::size_t>(m.num_support_vectors) * nf) {
        return bad("SVM sizes do not match");
      }
      for (const SvmModel::Pair& p : m.pairs) {
        if (p.a < 0 || p.b < 0 || p.a >= num_children || p.b >= num_children ||
            p.alpha.size() != p.sv_index.size()) {
          return bad("SVM pair out of range");
        }
        for (int s : p.sv_index) {
          if (s < 0 || s >= m.num_support_vectors) return bad("SVM support vector index out of range");
        }
      }
      break;
    }
  }
  return Status::Ok();
}

Status CheckTree(const ActivityModel& m) {
  const int nc = static_cast<int>(m.class_names.size());
  if (m.tree.num_classes != nc) return DataLoss("activity model: tree and class list differ");
  if (m.tree.nodes.empty()) return DataLoss("activity model: empty tree");
  const int nn = static_cast<int>(m.tree.nodes.size());
  for (int i = 0; i < nn; ++i) {
    const TreeNode& n = m.tree.nodes[static_cast<std::size_t>(i)];
    const std::size_t k = n.child_node.size();
    if (n.child_class.size() != k || n.child_classes.size() != k || k < 1) {
      return DataLoss("activity model: node '" + n.name + "' is malformed");
    }
    for (std::size_t c = 0; c < k; ++c) {
      // Children come after their parent (breadth-first), so the tree has no cycles.
      if (n.child_node[c] >= 0 ? (n.child_node[c] <= i || n.child_node[c] >= nn)
                               : (n.child_class[c] < 0 || n.child_class[c] >= nc)) {
        return DataLoss("activity model: node '" + n.name + "' has a bad child");
      }
    }
    AMBULO_RETURN_IF_ERROR(
        CheckRule(n.rule, static_cast<int>(m.feature_names.size()), static_cast<int>(k)));
  }
  return Status::Ok();
}

}  // namespace

std::string SerializeActivityModel(const ActivityModel& m) {
  Writer w;
  w.Raw(kMagic, sizeof kMagic);
  w.U32(m.version);
  w.Str(m.feature_set.name);
  w.U32(m.feature_set.groups);
  w.U8(m.feature_set.use_gyro ? 1 : 0);
  w.U8(m.feature_set.use_mag ? 1 : 0);
  w.VecF64(m.feature_set.band_edges_hz);
  w.F64(m.window.length_s);
  w.F64(m.window.hop_s);
  w.U32(static_cast<std::uint32_t>(m.sensors.size()));
  for (const SensorInput& s : m.sensors) {
    w.Str(s.id);
    w.F64(s.rate_hz);
    w.U8(s.has_mag ? 1 : 0);
  }
  w.VecStr(m.feature_names);
  w.VecStr(m.class_names);
  w.U64(m.seed);
  w.Str(m.patient_id);
  w.Str(m.tree.structure_name);
  w.I32(m.tree.num_classes);
  w.U32(static_cast<std::uint32_t>(m.tree.nodes.size()));
  for (const TreeNode& n : m.tree.nodes) {
    w.Str(n.name);
    w.VecI32(n.classes);
    w.U32(static_cast<std::uint32_t>(n.child_classes.size()));
    for (const std::vector<int>& c : n.child_classes) w.VecI32(c);
    w.VecI32(n.child_node);
    w.VecI32(n.child_class);
    w.F64(n.cv_error);
    WriteRule(w, n.rule);
  }
  return w.Take();
}

StatusOr<ActivityModel> ParseActivityModel(std::string_view bytes) {
  if (bytes.size() < sizeof kMagic + 4 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    return DataLoss("not an activity model (bad magic)");
  }
  Reader r(bytes.substr(sizeof kMagic));
  ActivityModel m;
  m.version = r.U32();
  if (m.version != kActivityModelVersion) {
    return FailedPrecondition("activity model schema version " + std::to_string(m.version) +
                              " is not supported (this build reads version " +
                              std::to_string(kActivityModelVersion) + ")");
  }
  m.feature_set.name = r.Str();
  m.feature_set.groups = r.U32();
  m.feature_set.use_gyro = r.U8() != 0;
  m.feature_set.use_mag = r.U8() != 0;
  m.feature_set.band_edges_hz = r.VecF64();
  m.window.length_s = r.F64();
  m.window.hop_s = r.F64();
  const std::size_t ns = r.Len(13);
  for (std::size_t i = 0; i < ns && r.ok(); ++i) {
    SensorInput s;
    s.id = r.Str();
    s.rate_hz = r.F64();
    s.has_mag = r.U8() != 0;
    m.sensors.push_back(std::move(s));
  }
  m.feature_names = r.VecStr();
  m.class_names = r.VecStr();
  m.seed = r.U64();
  m.patient_id = r.Str();
  m.tree.structure_name = r.Str();
  m.tree.num_classes = r.I32();
  const std::size_t nn = r.Len(16);
  for (std::size_t i = 0; i < nn && r.ok(); ++i) {
    TreeNode n;
    n.name = r.Str();
    n.classes = r.VecI32();
    const std::size_t nc = r.Len(4);
    for (std::size_t c = 0; c < nc && r.ok(); ++c) n.child_classes.push_back(r.VecI32());
    n.child_node = r.VecI32();
    n.child_class = r.VecI32();
    n.cv_error = r.F64();
    AMBULO_RETURN_IF_ERROR(ReadRule(r, n.rule));
    m.tree.nodes.push_back(std::move(n));
  }
  if (!r.ok()) return DataLoss("activity model is truncated");
  if (!r.AtEnd()) return DataLoss("activity model has trailing bytes");
  AMBULO_RETURN_IF_ERROR(CheckTree(m));
  return m;
}

std::vector<std::string> CommonSensors(const std::vector<Session>& sessions) {
  std::vector<std::string> out;
  if (sessions.empty()) return out;
  for (const ImuStream& imu : sessions[0].imus) {
    bool everywhere = true;
    for (const Session& s : sessions) everywhere = everywhere && s.FindImu(imu.sensor_id) != nullptr;
    if (everywhere) out.push_back(imu.sensor_id);
  }
  return out;
}

StatusOr<Dataset> BuildDataset(const std::vector<Session>& sessions, const FeatureSetSpec& spec,
                               const WindowParams& window,
                               const std::vector<std::string>& sensor_ids,
                               std::vector<SensorInput>* inputs) {
  if (sessions.empty()) return InvalidArgument("no sessions");
  Dataset data;
  for (std::size_t i = 0; i < sessions.size(); ++i) {
    const Session& s = sessions[i];
    AMBULO_ASSIGN_OR_RETURN(std::vector<SensorInput> in, SensorInputsFor(s, sensor_ids));
    if (i == 0 && inputs != nullptr) *inputs = in;
    AMBULO_ASSIGN_OR_RETURN(FeatureExtractor fx, FeatureExtractor::Create(spec, in, window));
    StatusOr<SessionWindows> w = ExtractSessionWindows(s, fx);
    if (!w.ok()) {
      return Status(w.status().code(), "session '" + s.meta.session_id + "': " + w.status().message());
    }
    const std::string group = s.meta.patient_id.empty() ? s.meta.session_id : s.meta.patient_id;
    AMBULO_RETURN_IF_ERROR(data.Append(*w, fx.names(), group));
  }
  return data;
}

StatusOr<ActivityModel> TrainActivityModel(const std::vector<Session>& sessions,
                                           const TrainConfig& config, TrainReport* report) {
  ActivityModel model;
  model.feature_set = config.feature_set;
  model.window = config.window;
  model.seed = config.tree.seed;
  const std::vector<std::string> sensors =
      config.sensors.empty() ? CommonSensors(sessions) : config.sensors;
  if (sensors.empty()) return InvalidArgument("the sessions have no sensor in common");
  AMBULO_ASSIGN_OR_RETURN(Dataset data, BuildDataset(sessions, config.feature_set, config.window,
                                                     sensors, &model.sensors));
  if (data.x.rows == 0) return FailedPrecondition("no labelled windows in the sessions");
  if (data.num_classes() < 2) return FailedPrecondition("training needs at least two activities");
  // Sorting the classes makes the model independent of the session order.
  std::vector<std::string> sorted = data.class_names;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> remap(sorted.size());
  for (std::size_t c = 0; c < data.class_names.size(); ++c) {
    remap[c] = static_cast<int>(std::find(sorted.begin(), sorted.end(), data.class_names[c]) - sorted.begin());
  }
  for (int& y : data.y) y = remap[static_cast<std::size_t>(y)];
  data.class_names = sorted;
  std::vector<CandidateStructure> candidates = config.structures;
  std::vector<int> rows(static_cast<std::size_t>(data.x.rows));
  for (int i = 0; i < data.x.rows; ++i) rows[static_cast<std::size_t>(i)] = i;
  if (candidates.empty()) {
    CandidateStructure def = DsadsDefaultStructure();
    std::vector<std::string> leaves;
    CollectLeaves(def.root, leaves);
    bool covers = true;
    for (const std::string& c : data.class_names) {
      covers = covers && std::find(leaves.begin(), leaves.end(), c) != leaves.end();
    }
    if (covers) candidates.push_back(std::move(def));
    StatusOr<CandidateStructure> automatic = AutoStructure(data, rows, config.tree);
    if (automatic.ok()) candidates.push_back(std::move(automatic).value());
    if (candidates.empty()) candidates.push_back(FlatStructure(data.class_names));
  }
  AMBULO_ASSIGN_OR_RETURN(model.tree, TrainHybridTree(data, rows, candidates, config.tree, report));
  model.feature_names = data.feature_names;
  model.class_names = data.class_names;
  return model;
}

StatusOr<std::vector<WindowResult>> ClassifySession(const ActivityModel& model,
                                                    const Session& session) {
  AMBULO_RETURN_IF_ERROR(CheckTree(model));
  std::vector<std::string> ids;
  for (const SensorInput& s : model.sensors) ids.push_back(s.id);
  AMBULO_ASSIGN_OR_RETURN(std::vector<SensorInput> inputs, SensorInputsFor(session, ids));
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    if (model.sensors[i].has_mag && model.feature_set.use_mag && !inputs[i].has_mag) {
      return FailedPrecondition("sensor '" + inputs[i].id + "' has no magnetometer, which the model needs");
    }
    inputs[i].has_mag = model.feature_set.use_mag;
  }
  AMBULO_ASSIGN_OR_RETURN(FeatureExtractor fx,
                          FeatureExtractor::Create(model.feature_set, inputs, model.window));
  if (fx.names() != model.feature_names) {
    return FailedPrecondition("the model's feature names do not match its feature set");
  }
  AMBULO_ASSIGN_OR_RETURN(SessionWindows windows, ExtractSessionWindows(session, fx));
  TreeClassifier classifier(model.tree);
  std::vector<WindowResult> out;
  for (int r = 0; r < windows.features.rows; ++r) {
    WindowResult w;
    w.start_s = windows.start_s[static_cast<std::size_t>(r)];
    w.end_s = windows.end_s[static_cast<std::size_t>(r)];
    w.posterior.resize(model.class_names.size());
    w.activity = classifier.Classify(windows.features.row(r), w.posterior);
    w.confidence = w.posterior[static_cast<std::size_t>(w.activity)];
    out.push_back(std::move(w));
  }
  return out;
}

StatusOr<ActivityModel> PersonalizeModel(const ActivityModel& model,
                                         const std::vector<Session>& sessions,
                                         double seconds_per_activity,
                                         const PersonalizeOptions& options) {
  if (!(seconds_per_activity > 0)) return InvalidArgument("seconds per activity must be > 0");
  std::vector<std::string> ids;
  for (const SensorInput& s : model.sensors) ids.push_back(s.id);
  for (const Session& s : sessions) {
    for (const Label& l : s.labels) {
      if (std::find(model.class_names.begin(), model.class_names.end(), l.activity) ==
          model.class_names.end()) {
        return InvalidArgument("label '" + l.activity + "' of session '" + s.meta.session_id +
                               "' is not an activity of the model");
      }
    }
  }
  AMBULO_ASSIGN_OR_RETURN(Dataset data, BuildDataset(sessions, model.feature_set, model.window, ids));
  if (data.feature_names != model.feature_names) {
    return FailedPrecondition("personalization features do not match the model's");
  }
  // Express the labels in the model's class indices.
  for (int& y : data.y) {
    const std::string& name = data.class_names[static_cast<std::size_t>(y)];
    y = static_cast<int>(std::find(model.class_names.begin(), model.class_names.end(), name) -
                         model.class_names.begin());
  }
  data.class_names = model.class_names;
  std::vector<int> adapt;
  for (int g = 0; g < data.num_groups(); ++g) {
    std::vector<int> a, unused;
    SplitForPersonalization(data, g, seconds_per_activity, model.window.length_s, a, unused);
    adapt.insert(adapt.end(), a.begin(), a.end());
  }
  if (adapt.empty()) return FailedPrecondition("no labelled windows for personalization");
  ActivityModel out = model;
  AMBULO_ASSIGN_OR_RETURN(out.tree, PersonalizeTree(model.tree, data, adapt, options));
  out.patient_id = data.group_names.size() == 1 ? data.group_names[0] : std::string();
  return out;
}

}  // namespace ambulo::motion::activity
