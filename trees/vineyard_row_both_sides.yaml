# Both sides of a row: the robot walks the alley between two vine lines and works
# every vine of both, each once. The order that keeps walking and turning least is a
# loop: down the alley working the line on the arm's side, one turn just past
# the row's end, and back up the alley working the other line - which is then on the
# arm's side. Each side is one instance of the row_mission template (docs/mission.md)
# whose initial row fit takes the line on the arm side of the robot (`row_side: arm`,
# the robot profile's `approach.arm_side`), so the approach pose always faces the way
# that puts the vine on the arm's side. Run it on the alley scenario:
#   vinum run vineyard_row_both_sides --scenario two_rows
name: vineyard_row_both_sides
description: Walk down the alley working the vines on the arm's side, turn, and walk back working the other line.
imports:
  - subtrees/row_mission.yaml
params:
  segmenter: bark_robust
  row_method: ransac      # the robust fit finds both lines of the alley
  trunk_point: lower_band
  closed_loop: true
  row_side: arm           # each side's row fit takes the line on the arm's side
  turn_advance: 1.0       # metres walked on before the turn: the other line's last vines come into view
  turn_timeout: 30.0      # mission seconds for the turn at the row's end
tree:
  sequence:
    name: BothSides
    memory: true
    children:
      - subtree: {id: row_mission, name: FirstSide}
      - TurnAround: {name: TurnGoal, ports: {advance: "${turn_advance}", goal: "{turn_goal}"}}
      - NavigateTo: {name: TurnAtRowEnd, ports: {goal: "{turn_goal}", timeout: "${turn_timeout}"}}
      - subtree: {id: row_mission, name: SecondSide}
