// A small C++ layer over the Cyclone DDS C API: RAII entities that own their handles, typed writers
// and readers over the generated C structs, and a waitset. Every DDS return code is checked.
//
// Errors: creating an entity that fails throws DdsError (caught once per process, at main); nothing
// after creation throws: writing and taking return a Status, and a loan is returned on every path. Readers
// and writers are used from one thread each; no listeners are used (listeners run on Cyclone's own
// threads), so everything is driven by WaitSet::Wait. The DDS config is given per domain
// (dds_create_domain), never through the environment.
#pragma once

#include <dds/dds.h>

#include <chrono>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "gait/status.h"
#include "idl/qos.h"

namespace gaitopt::wire {

class DdsError : public std::runtime_error {
 public:
  DdsError(const std::string& what, dds_return_t code);
};

// Throws DdsError when code < 0.
dds_entity_t CheckEntity(dds_entity_t code, const std::string& what);
void CheckReturn(dds_return_t code, const std::string& what);

// Owns one DDS entity handle; deletes it (and its children) on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  ~Entity();
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return handle_; }

 private:
  dds_entity_t handle_ = 0;
};

// Domain participant. When dds_config_uri is not empty it becomes CYCLONEDDS_URI for this process
// before the domain is created (all participants of a process share one domain configuration).
class Participant {
 public:
  Participant(int domain_id, const std::string& dds_config_uri);
  dds_entity_t get() const { return entity_.get(); }
  int domain_id() const { return domain_id_; }

 private:
  // This participant's use of its domain (created from the config by the first, deleted with the last).
  class DomainRef {
   public:
    DomainRef(int domain_id, const std::string& config);
    ~DomainRef();
    DomainRef(const DomainRef&) = delete;
    DomainRef& operator=(const DomainRef&) = delete;

   private:
    int domain_id_;
  };
  int domain_id_;
  DomainRef domain_;  // before entity_: the participant is deleted before its domain
  Entity entity_;
};

// A topic of generated type C (descriptor from idlc) with the QoS profile's topic QoS.
class Topic {
 public:
  Topic(const Participant& participant, const dds_topic_descriptor_t* descriptor, const std::string& name,
        const Qos& qos);
  dds_entity_t get() const { return entity_.get(); }

 private:
  Entity entity_;
};

class UntypedWriter {
 public:
  UntypedWriter(const Participant& participant, const dds_topic_descriptor_t* descriptor,
                const std::string& topic_name, const Qos& qos);
  // Writes one sample (a pointer to the generated C struct). Fails with the DDS reason, e.g. a timeout
  // when the history stays full longer than the QoS's max_blocking_time (the sample is then NOT sent).
  Status WriteSample(const void* sample);
  // Disposes and unregisters the instance keyed like `sample`.
  Status DisposeSample(const void* sample);
  int MatchedReaders() const;
  // Waits until at least `count` readers match or the timeout passes; true when they matched.
  bool WaitForReaders(int count, std::chrono::milliseconds timeout) const;
  dds_entity_t get() const { return writer_.get(); }
  const std::string& topic_name() const { return topic_name_; }

 private:
  std::string topic_name_;
  Topic topic_;
  Entity writer_;
};

// One sample as taken from a reader: the data (valid only when valid_data) and its instance state.
template <typename C>
struct TakenSample {
  bool valid_data = false;
  bool instance_alive = true;  // false once every writer of the instance is gone or it was disposed
  dds_instance_handle_t publication_handle = 0;
  const C* data = nullptr;
};

// Samples taken on loan from a reader, returned when the guard ends, on every path out of its scope
// (a visitor that throws included). Return() gives the loan back early and reports a failure as a Status.
class LoanGuard {
 public:
  LoanGuard(dds_entity_t reader, void** samples, int count) : reader_(reader), samples_(samples), count_(count) {}
  ~LoanGuard() { (void)Return(); }
  LoanGuard(const LoanGuard&) = delete;
  LoanGuard& operator=(const LoanGuard&) = delete;
  // Returns the loan (once); the DDS error when that fails.
  Status Return();

 private:
  dds_entity_t reader_;
  void** samples_;
  int count_;
};

class UntypedReader {
 public:
  UntypedReader(const Participant& participant, const dds_topic_descriptor_t* descriptor,
                const std::string& topic_name, const Qos& qos);
  // Takes up to `max` samples on loan; call the visitor for each; returns the loan.
  // Returns the number of samples taken or the DDS error.
  template <typename C, typename Visitor>
  Result<int> Take(Visitor&& visitor, int max = 64);
  // The condition a WaitSet waits on: "this reader has samples not yet taken".
  dds_entity_t condition() const { return condition_.get(); }
  int MatchedWriters() const;
  // The partitions of the writer a sample came from (TakenSample::publication_handle); NotFound once that
  // writer is gone and was never asked about before. Answers are remembered, so a writer's last samples
  // (its unregistration when it dies) are still attributed after it has gone.
  Result<std::vector<std::string>> WriterPartitions(dds_instance_handle_t publication_handle);
  dds_entity_t get() const { return reader_.get(); }

 private:
  static constexpr std::size_t kMaxRememberedWriters = 65536;
  Result<int> TakeRaw(void** samples, dds_sample_info_t* infos, int max);
  std::map<dds_instance_handle_t, std::vector<std::string>> writer_partitions_;
  std::string topic_name_;
  Topic topic_;
  Entity reader_;
  Entity condition_;
};

template <typename C, typename Visitor>
Result<int> UntypedReader::Take(Visitor&& visitor, int max) {
  std::vector<void*> samples(static_cast<size_t>(max), nullptr);
  std::vector<dds_sample_info_t> infos(static_cast<size_t>(max));
  Result<int> taken = TakeRaw(samples.data(), infos.data(), max);
  if (!taken.ok()) return taken;
  LoanGuard loan(reader_.get(), samples.data(), *taken);
  for (int i = 0; i < *taken; ++i) {
    TakenSample<C> sample;
    sample.valid_data = infos[i].valid_data;
    sample.instance_alive = infos[i].instance_state == DDS_IST_ALIVE;
    sample.publication_handle = infos[i].publication_handle;
    sample.data = static_cast<const C*>(samples[i]);
    visitor(sample);
  }
  if (Status returned = loan.Return(); !returned.ok()) return returned.Prefixed(topic_name_ + ": ");
  return taken;
}

// Waits on reader conditions (and a guard condition that other threads or signal handlers may trigger).
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  void Attach(dds_entity_t condition);
  // Blocks until an attached condition triggers or the timeout passes. Returns true when triggered.
  // Throws DdsError only if the waitset itself is broken (a deleted entity).
  bool Wait(std::chrono::milliseconds timeout);
  // Wakes a Wait from another thread. Not for signal handlers: they set a flag that the loop, waiting
  // with a short timeout, checks.
  void Wake();

 private:
  Entity waitset_;
};

}  // namespace gaitopt::wire
