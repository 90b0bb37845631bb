// The server's writers of the topics routed per agent (assignments and acks): one writer per agent, in
// that agent's DDS partition (wire::AgentPartition), so an agent receives only its own messages and the
// work per agent stays flat as agents are added. Writers are made when an agent first shows up and kept
// for at most kMaxAgents agents, beyond which the set starts afresh (a writer is remade on next use).
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>

#include "gait/status.h"
#include "idl/messages.h"

namespace gaitopt::server {

template <typename Msg>
class AgentWriters {
 public:
  static constexpr std::size_t kMaxAgents = 1024;

  explicit AgentWriters(const wire::Participant& participant) : participant_(participant) {}

  // Makes agent_id's writer now, so that it has matched the agent's reader by the time it is needed.
  Status Prepare(const std::string& agent_id) { return WriterFor(agent_id).status(); }
  // Writes msg in agent_id's partition.
  Status Write(const std::string& agent_id, const Msg& msg) {
    Result<wire::Writer<Msg>*> writer = WriterFor(agent_id);
    if (!writer.ok()) return writer.status();
    return (*writer)->Write(msg);
  }

 private:
  Result<wire::Writer<Msg>*> WriterFor(const std::string& agent_id) {
    auto found = writers_.find(agent_id);
    if (found != writers_.end()) return found->second.get();
    if (writers_.size() >= kMaxAgents) writers_.clear();
    try {
      auto made = std::make_unique<wire::Writer<Msg>>(participant_, wire::AgentPartition(agent_id));
      return writers_.emplace(agent_id, std::move(made)).first->second.get();
    } catch (const wire::DdsError& error) {
      return Status::Unavailable("no writer for agent " + agent_id + ": " + error.what());
    }
  }

  const wire::Participant& participant_;
  std::map<std::string, std::unique_ptr<wire::Writer<Msg>>> writers_;
};

}  // namespace gaitopt::server
