#include "idl/dds.h"

#include <map>
#include <mutex>
#include <thread>

namespace gaitopt::wire {

DdsError::DdsError(const std::string& what, dds_return_t code)
    : std::runtime_error(what + ": " + dds_strretcode(code)) {}

dds_entity_t CheckEntity(dds_entity_t code, const std::string& what) {
  if (code < 0) throw DdsError(what, code);
  return code;
}

void CheckReturn(dds_return_t code, const std::string& what) {
  if (code < 0) throw DdsError(what, code);
}

Entity::~Entity() {
  if (handle_ > 0) dds_delete(handle_);
}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = other.handle_;
    other.handle_ = 0;
  }
  return *this;
}

namespace {

// The process's DDS domains created from a config: each is created (dds_create_domain) by the first
// participant that asks for it and deleted with the last one, so a process that ends announces its
// departure as a process with an implicit domain does. Later participants on the same domain share it and
// must ask for the same config.
struct DomainUse {
  std::string config;
  dds_entity_t handle = 0;  // 0: Cyclone's implicit domain (no config given)
  int participants = 0;
};

std::mutex& DomainsMutex() {
  static std::mutex mutex;
  return mutex;
}

std::map<int, DomainUse>& Domains() {
  static std::map<int, DomainUse> domains;
  return domains;
}

dds_entity_t CreateParticipant(int domain_id) {
  return CheckEntity(dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr),
                     "creating the DDS participant on domain " + std::to_string(domain_id));
}

}  // namespace

Participant::DomainRef::DomainRef(int domain_id, const std::string& config) : domain_id_(domain_id) {
  if (domain_id < 0 || domain_id > 232)
    throw DdsError("domain id " + std::to_string(domain_id) + " is outside 0..232", DDS_RETCODE_BAD_PARAMETER);
  std::lock_guard<std::mutex> lock(DomainsMutex());
  auto found = Domains().find(domain_id);
  if (found != Domains().end()) {
    if (!config.empty() && found->second.config != config)
      throw DdsError("DDS domain " + std::to_string(domain_id) + " is already configured in this process with " +
                         (found->second.config.empty() ? std::string("the default config") : found->second.config),
                     DDS_RETCODE_PRECONDITION_NOT_MET);
    ++found->second.participants;
    return;
  }
  DomainUse use{config, 0, 1};
  if (!config.empty()) {
    use.handle = dds_create_domain(static_cast<dds_domainid_t>(domain_id), config.c_str());
    if (use.handle < 0) throw DdsError("creating DDS domain " + std::to_string(domain_id) + " from " + config, use.handle);
  }
  Domains().emplace(domain_id, use);
}

Participant::DomainRef::~DomainRef() {
  std::lock_guard<std::mutex> lock(DomainsMutex());
  auto found = Domains().find(domain_id_);
  if (found == Domains().end() || --found->second.participants > 0) return;
  if (found->second.handle > 0) dds_delete(found->second.handle);
  Domains().erase(found);
}

Participant::Participant(int domain_id, const std::string& dds_config_uri)
    : domain_id_(domain_id), domain_(domain_id, dds_config_uri), entity_(CreateParticipant(domain_id)) {}

Topic::Topic(const Participant& participant, const dds_topic_descriptor_t* descriptor, const std::string& name,
             const Qos& qos)
    : entity_(CheckEntity(dds_create_topic(participant.get(), descriptor, name.c_str(), qos.get(), nullptr),
                          "creating topic " + name)) {}

UntypedWriter::UntypedWriter(const Participant& participant, const dds_topic_descriptor_t* descriptor,
                             const std::string& topic_name, const Qos& qos)
    : topic_name_(topic_name),
      topic_(participant, descriptor, topic_name, qos),
      writer_(CheckEntity(dds_create_writer(participant.get(), topic_.get(), qos.get(), nullptr),
                          "creating a writer on " + topic_name)) {}

Status UntypedWriter::WriteSample(const void* sample) {
  const dds_return_t code = dds_write(writer_.get(), sample);
  if (code < 0) return Status::Unavailable("writing to " + topic_name_ + " failed: " + dds_strretcode(code));
  return Status::Ok();
}

Status UntypedWriter::DisposeSample(const void* sample) {
  const dds_return_t code = dds_unregister_instance(writer_.get(), sample);
  if (code < 0) return Status::Unavailable("unregistering on " + topic_name_ + " failed: " + dds_strretcode(code));
  return Status::Ok();
}

int UntypedWriter::MatchedReaders() const {
  dds_publication_matched_status_t status{};
  if (dds_get_publication_matched_status(writer_.get(), &status) < 0) return 0;
  return static_cast<int>(status.current_count);
}

bool UntypedWriter::WaitForReaders(int count, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (MatchedReaders() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

UntypedReader::UntypedReader(const Participant& participant, const dds_topic_descriptor_t* descriptor,
                             const std::string& topic_name, const Qos& qos)
    : topic_name_(topic_name),
      topic_(participant, descriptor, topic_name, qos),
      reader_(CheckEntity(dds_create_reader(participant.get(), topic_.get(), qos.get(), nullptr),
                          "creating a reader on " + topic_name)),
      condition_(CheckEntity(dds_create_readcondition(reader_.get(), DDS_ANY_STATE),
                             "creating a read condition on " + topic_name)) {}

Result<int> UntypedReader::TakeRaw(void** samples, dds_sample_info_t* infos, int max) {
  const dds_return_t code =
      dds_take(reader_.get(), samples, infos, static_cast<size_t>(max), static_cast<uint32_t>(max));
  if (code < 0) return Status::Unavailable("taking from " + topic_name_ + " failed: " + dds_strretcode(code));
  return static_cast<int>(code);
}

Status LoanGuard::Return() {
  if (count_ <= 0) return Status::Ok();
  const dds_return_t code = dds_return_loan(reader_, samples_, count_);
  count_ = 0;
  if (code < 0) return Status::Unavailable(std::string("returning a loan failed: ") + dds_strretcode(code));
  return Status::Ok();
}

int UntypedReader::MatchedWriters() const {
  dds_subscription_matched_status_t status{};
  if (dds_get_subscription_matched_status(reader_.get(), &status) < 0) return 0;
  return static_cast<int>(status.current_count);
}

Result<std::vector<std::string>> UntypedReader::WriterPartitions(dds_instance_handle_t publication_handle) {
  if (auto known = writer_partitions_.find(publication_handle); known != writer_partitions_.end()) return known->second;
  dds_builtintopic_endpoint_t* writer = dds_get_matched_publication_data(reader_.get(), publication_handle);
  if (writer == nullptr) return Status::NotFound("the writer of a sample on " + topic_name_ + " is gone");
  std::vector<std::string> partitions;
  uint32_t count = 0;
  char** names = nullptr;
  if (writer->qos != nullptr && dds_qget_partition(writer->qos, &count, &names)) {
    for (uint32_t i = 0; i < count; ++i) {
      partitions.emplace_back(names[i]);
      dds_free(names[i]);
    }
    dds_free(names);
  }
  dds_builtintopic_free_endpoint(writer);
  if (writer_partitions_.size() >= kMaxRememberedWriters) writer_partitions_.clear();
  writer_partitions_.emplace(publication_handle, partitions);
  return partitions;
}

WaitSet::WaitSet(const Participant& participant)
    : waitset_(CheckEntity(dds_create_waitset(participant.get()), "creating a waitset")) {}

void WaitSet::Attach(dds_entity_t condition) {
  CheckReturn(dds_waitset_attach(waitset_.get(), condition, condition), "attaching to a waitset");
}

bool WaitSet::Wait(std::chrono::milliseconds timeout) {
  const dds_return_t code = dds_waitset_wait(waitset_.get(), nullptr, 0, DDS_MSECS(timeout.count()));
  if (code < 0) {
    // Only a deleted waitset fails here; waiting out the timeout keeps a caller's loop from spinning.
    std::this_thread::sleep_for(timeout);
    return false;
  }
  (void)dds_waitset_set_trigger(waitset_.get(), false);
  return code > 0;
}

void WaitSet::Wake() { (void)dds_waitset_set_trigger(waitset_.get(), true); }

}  // namespace gaitopt::wire
