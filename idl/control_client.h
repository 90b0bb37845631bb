// The client side of the control topics (query, admin, reply): send a command-line verb with a JSON body to the
// running gaitopt-server and wait for its JSON answer. Used by `gaitopt` and by agents that need to read
// or annotate a study (e.g. `gaitopt-sim calibrate`).
#pragma once

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "gait/status.h"
#include "idl/messages.h"

namespace gaitopt::wire {

class ControlClient {
 public:
  // client_id must be unique among the domain's clients; DefaultClientId() gives "<prefix>-<host>-<pid>-<random>".
  ControlClient(const Participant& participant, std::string client_id);
  // Sends one request, on the query topic for a query verb and on the admin topic otherwise, and waits
  // for the reply, sending it again (same request id) after 1 s without one, then
  // after 2 s, 4 s, .... Fails with the server's error, with PermissionDenied when this participant's DDS
  // Security permissions do not let it publish on that topic, or when no server answers within the
  // timeout (the message says how to read a database file instead).
  Result<nlohmann::json> Ask(const std::string& verb, const nlohmann::json& body, std::chrono::milliseconds timeout);

 private:
  // The request writer of the topic, made on first use (a viewer may have only the query topic).
  template <typename Msg>
  Result<Writer<Msg>*> WriterFor(std::unique_ptr<Writer<Msg>>* writer, const char* topic);
  // Sends request once the server is matched and waits for its reply.
  template <typename Msg>
  Result<nlohmann::json> Exchange(Writer<Msg>& writer, const Msg& request, std::chrono::milliseconds timeout);

  const Participant& participant_;
  int domain_id_;
  std::string client_id_;
  std::uint64_t next_request_id_ = 1;
  std::unique_ptr<Writer<QueryRequestMsg>> query_writer_;
  std::unique_ptr<Writer<ControlRequestMsg>> admin_writer_;
  Reader<ControlReplyMsg> reader_;
  WaitSet waitset_;
};

std::string DefaultClientId(const std::string& prefix);

}  // namespace gaitopt::wire
